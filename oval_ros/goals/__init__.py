"""Goals as people type them: parsing and one resolution that every component uses."""
