"""Goals and labels as people type them, no ROS: ``labels`` (validation, normalisation, junk
filter, shared by memory labels and goals), ``parsing`` (head, modifiers), ``spelling``,
``synonyms`` (the layered lexicon / WordNet / LLM provider), ``embedding`` (concept matcher),
``concepts`` (the concept a label names), ``resolution`` (one resolution per goal, which
query, verification and status all use) and ``wordings`` (the wording benchmark)."""
