"""Open-semantic memory of the OVAL paper (§III-C, §III-D), no ROS.

Modules: ``descriptors`` (X, H, C), ``matching`` (S_m screening), ``features``
(local-feature matcher), ``entry`` (entry and merge rule), ``store`` (the memory), ``kmp`` and
``query`` (goal search), ``persistence`` (SQLite). The vocabulary both labels and goals speak
(label normalisation, synonyms, concepts) is :mod:`oval_ros.goals`.
"""

from oval_ros.goals.synonyms import SynonymProvider, SynonymResult
from oval_ros.memory.entry import EntryConfig, MemoryEntry
from oval_ros.memory.query import QueryResult
from oval_ros.memory.store import DetectionFate, Fate, MemoryConfig, MemoryStore

__all__ = [
    "DetectionFate", "EntryConfig", "Fate", "MemoryConfig", "MemoryEntry", "MemoryStore",
    "QueryResult", "SynonymProvider", "SynonymResult",
]
