"""What the agent reads about the world, as a protocol, and its in-process implementation.

The agent sees the world only through :class:`WorldView`. Everything in it must be
computable from what crosses the ROS graph, so that the navigation node can implement the
same protocol from mirrored topics: the map as ``ObstacleMap.from_occupancy`` of an
OccupancyGrid (frontiers are re-extracted from it with :func:`frontiers_of`), memory
entries as (id, label, position, confidence). ``obstacle_map().version`` must change
whenever the map's content does (the path follower rechecks its path then).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from typing import Protocol

from oval_ros.goals.concepts import default_concepts
from oval_ros.goals.labels import LabelConfig, LabelPreprocessor
from oval_ros.mapping.frontiers import Frontier, FrontierConfig, extract_frontiers
from oval_ros.mapping.obstacle_map import ObstacleMap, ObstacleMapConfig, OccupancyExport
from oval_ros.memory.entry import EvidenceConfig, MemoryEntry, reject_terms
from oval_ros.memory.query import (
    LabelIndex,
    QueryConfig,
    QueryResult,
    labels_naming,
    query,
    share_step_of,
)
from oval_ros.memory.store import MemoryStore
from oval_ros.navigation.percept import Candidate

RememberedObject = tuple[tuple[float, float], str]


class WorldView(Protocol):
    """The agent's read access to map and memory, plus removing a rejected entry."""

    def obstacle_map(self) -> ObstacleMap:
        """The current obstacle map (read-only for the agent)."""
        ...

    def frontiers(self, robot_xy: tuple[float, float]) -> list[Frontier]:
        """Current frontier waypoints reachable from ``robot_xy``."""
        ...

    def candidates(self, terms: Sequence[str], preferences: Sequence[str] = ()
                   ) -> list[Candidate]:
        """Entries whose label evidence names a term (goal first, then synonyms) as its head
        noun phrase; ``preferences``: the goal's modifiers (they mark candidates)."""
        ...

    def remembered_objects(self) -> list[RememberedObject]:
        """Every labelled entry's ((x, y), top label), for the semantic frontier term o_s."""
        ...

    def reject_entry(self, entry_id: int, terms: Sequence[str]) -> bool:
        """Verification failed at an entry: it is not a ``terms[0]`` (synonyms ``terms[1:]``);
        False when it is unknown."""
        ...


def frontiers_of(omap: ObstacleMap, robot_xy: tuple[float, float],
                 config: FrontierConfig) -> list[Frontier]:
    """Frontiers of a map at a pose: the one extraction both implementations use."""
    return extract_frontiers(omap, robot_xy, config)


def candidates_of(result: QueryResult, config: QueryConfig) -> list[Candidate]:
    """A query's entries as the agent sees them, by id (the agent ranks them itself)."""
    out = []
    for e in sorted(result.entries, key=lambda e: e.id):
        p = e.position
        out.append(Candidate(e.id, e.label, (float(p[0]), float(p[1]), float(p[2])),
                             float(e.confidence),
                             share_step_of(result.shares.get(e.id, 1.0), config.share_step),
                             e.id in result.preferred, int(e.observations),
                             float(e.extent)))
    return out


def remembered_of(entries: Sequence[MemoryEntry]) -> list[RememberedObject]:
    """((x, y), top label) of every entry that still has a label, in the given order."""
    return [((float(e.position[0]), float(e.position[1])), e.label) for e in entries if e.label]


class InProcessWorldView:
    """:class:`WorldView` over a live ObstacleMap and MemoryStore (benchmark harness).

    Frontiers are extracted on demand and cached per (map version, robot position), which
    gives the same list as extracting them after every frame.
    """

    def __init__(self, omap: ObstacleMap, memory: MemoryStore,
                 frontier_config: FrontierConfig | None = None) -> None:
        self.omap = omap
        self.memory = memory
        self.frontier_config = frontier_config or FrontierConfig()
        self._frontier_cache: tuple[int, tuple[float, float], list[Frontier]] | None = None

    def obstacle_map(self) -> ObstacleMap:
        """The live map."""
        return self.omap

    def frontiers(self, robot_xy: tuple[float, float]) -> list[Frontier]:
        """Frontiers extracted from the live map (cached while nothing changed)."""
        key = (self.omap.version, (float(robot_xy[0]), float(robot_xy[1])))
        if self._frontier_cache is None or self._frontier_cache[:2] != key:
            found = frontiers_of(self.omap, key[1], self.frontier_config)
            self._frontier_cache = (key[0], key[1], found)
        return list(self._frontier_cache[2])

    def candidates(self, terms: Sequence[str], preferences: Sequence[str] = ()
                   ) -> list[Candidate]:
        """The memory's word-boundary query for the goal (first term) and its synonyms."""
        if not terms:
            return []
        result = self.memory.query(terms[0], terms[1:], preferences=preferences)
        return candidates_of(result, self.memory.config.query)

    def remembered_objects(self) -> list[RememberedObject]:
        """((x, y), top label) of every labelled entry, by id."""
        return remembered_of(self.memory.entries())

    def reject_entry(self, entry_id: int, terms: Sequence[str]) -> bool:
        """Discount the entry's goal evidence in the memory store."""
        return bool(terms) and self.memory.reject(entry_id, terms[0], terms[1:]) is not None


class MirrorWorldView:
    """:class:`WorldView` over copies of what the ROS graph publishes (navigation node).

    The map arrives as an occupancy export (rebuilt with ``ObstacleMap.from_occupancy``;
    its version is bumped per update so the follower notices changes), frontiers as the
    mapping node extracted them at that frame, and memory entries without crops. A
    rejection is applied to the mirror at once and forwarded by ``on_reject`` to the memory
    node; until a publication counts it (``MemoryEntry.rejections``) the mirror applies it
    again on top of each newer publication.
    """

    def __init__(self, map_config: ObstacleMapConfig,
                 on_reject: Callable[[int, Sequence[str]], None] | None = None,
                 query_config: QueryConfig | None = None,
                 evidence: EvidenceConfig | None = None,
                 concepts: Callable[[str], str] | None = None) -> None:
        self.map_config = map_config
        self.on_reject = on_reject
        self.query_config = query_config or QueryConfig()
        self.evidence = evidence or EvidenceConfig()
        self.concepts = concepts or default_concepts()  # as the memory node's S_i
        self._map = ObstacleMap(map_config)
        self._versions = 0
        self._frontiers: list[Frontier] = []
        self._entries: dict[int, MemoryEntry] = {}
        self._index = LabelIndex()
        # entry id -> (its rejection count once applied, goal terms), oldest first.
        self._rejections: dict[int, list[tuple[int, tuple[str, ...]]]] = {}
        self._preprocessor = LabelPreprocessor(LabelConfig())

    def set_map(self, occ: OccupancyExport) -> None:
        """Replace the map by a newer export."""
        self._versions += 1
        self._map = ObstacleMap.from_occupancy(occ, self.map_config)
        self._map.version = self._versions

    def set_frontiers(self, frontiers: list[Frontier]) -> None:
        """Replace the frontiers by a newer extraction."""
        self._frontiers = list(frontiers)

    def set_entries(self, entries: Sequence[MemoryEntry]) -> None:
        """Replace the memory mirror by a newer publication (pending rejections re-applied)."""
        self._entries = {e.id: e for e in entries}
        self._index = LabelIndex()
        for e in self._entries.values():
            self._index.add_entry(e)
        self._reapply_rejections(self._entries)

    def update_entries(self, changed: Sequence[MemoryEntry], removed: Sequence[int]) -> None:
        """Apply one change of the memory: entries inserted or updated, ids removed (work
        in proportion to the change, not to the memory)."""
        for entry_id in removed:
            gone = self._entries.pop(entry_id, None)
            if gone is not None:
                self._index.remove_entry(gone)
        for e in changed:
            old = self._entries.get(e.id)
            if old is not None:
                self._index.remove_entry(old)
            self._entries[e.id] = e
            self._index.add_entry(e)
        self._reapply_rejections([e.id for e in changed])

    def _reapply_rejections(self, ids: Iterable[int]) -> None:
        """Rejections requested but not yet counted by the memory, on these entries."""
        for entry_id in ids:
            entry = self._entries.get(entry_id)
            if entry is None:
                continue
            for count, terms in self._rejections.get(entry_id, []):
                if entry.rejections < count:
                    self._apply_rejection(entry, terms)

    def clear_rejections(self) -> None:
        """Forget requested rejections (the memory was cleared or another scene loaded)."""
        self._rejections.clear()

    def obstacle_map(self) -> ObstacleMap:
        """The latest mirrored map."""
        return self._map

    def frontiers(self, robot_xy: tuple[float, float]) -> list[Frontier]:
        """The mapping node's frontiers of the latest frame (extracted at this pose)."""
        return list(self._frontiers)

    def candidates(self, terms: Sequence[str], preferences: Sequence[str] = ()
                   ) -> list[Candidate]:
        """The memory core's query over the mirror."""
        if not terms:
            return []
        result = query(terms[0], terms[1:], self._index, self._entries, self._preprocessor,
                       config=self.query_config, preferences=preferences)
        return candidates_of(result, self.query_config)

    def remembered_objects(self) -> list[RememberedObject]:
        """((x, y), top label) of every labelled mirrored entry, by id."""
        return remembered_of([e for _, e in sorted(self._entries.items())])

    def reject_entry(self, entry_id: int, terms: Sequence[str]) -> bool:
        """Discount the goal evidence in the mirror at once and ask the memory node to."""
        entry = self._entries.get(entry_id)
        if entry is None or not terms:
            return False
        self._rejections.setdefault(entry_id, []).append((entry.rejections + 1, tuple(terms)))
        self._apply_rejection(entry, terms)
        if self.on_reject is not None:
            self.on_reject(entry_id, terms)
        return True

    def _apply_rejection(self, entry: MemoryEntry, terms: Sequence[str]) -> None:
        """What :meth:`MemoryStore.reject` does to the entry, on the mirror."""
        names = labels_naming(terms[0], terms[1:], self._index, self._preprocessor)
        for label in reject_terms(entry, sorted(names & set(entry.labels)), self.evidence,
                                  self.concepts):
            self._index.remove(entry.id, label)
