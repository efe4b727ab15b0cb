"""Open-semantic memory of the OVAL paper (§III-C, §III-D), no ROS.

Modules: ``preprocess`` (label validation, normalisation, junk filter), ``descriptors``
(X, H, C), ``matching`` (S_m screening), ``features`` (local-feature matcher), ``entry``
(entry and merge rule), ``store`` (the memory), ``kmp`` and ``query`` (goal search),
``synonyms`` (layered goal synonyms), ``persistence`` (SQLite).
"""

from oval_ros.memory.entry import EntryConfig, MemoryEntry
from oval_ros.memory.query import QueryResult
from oval_ros.memory.store import DetectionFate, Fate, MemoryConfig, MemoryStore
from oval_ros.memory.synonyms import SynonymProvider, SynonymResult

__all__ = [
    "DetectionFate", "EntryConfig", "Fate", "MemoryConfig", "MemoryEntry", "MemoryStore",
    "QueryResult", "SynonymProvider", "SynonymResult",
]
