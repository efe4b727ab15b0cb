"""What the agent reads about the world, as a protocol, and its in-process implementation.

The agent sees the world only through :class:`WorldView`. Everything in it must be
computable from what crosses the ROS graph, so that the navigation node can implement the
same protocol from mirrored topics: the map as ``ObstacleMap.from_occupancy`` of an
OccupancyGrid (frontiers are re-extracted from it with :func:`frontiers_of`), memory
entries as (id, label, position, confidence). ``obstacle_map().version`` must change
whenever the map's content does (the path follower rechecks its path then).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Protocol

from oval_ros.mapping.frontiers import Frontier, FrontierConfig, extract_frontiers
from oval_ros.mapping.obstacle_map import ObstacleMap, ObstacleMapConfig, OccupancyExport
from oval_ros.memory.entry import MemoryEntry
from oval_ros.memory.preprocess import LabelConfig, LabelPreprocessor
from oval_ros.memory.query import LabelIndex, query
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

    def candidates(self, terms: Sequence[str]) -> list[Candidate]:
        """Entries whose label holds a term (goal first, then synonyms) as its head noun phrase."""
        ...

    def remembered_objects(self) -> list[RememberedObject]:
        """Every entry's ((x, y), label), for the semantic frontier term o_s."""
        ...

    def remove_entry(self, entry_id: int) -> bool:
        """Forget an entry that failed verification; False when it is unknown."""
        ...


def frontiers_of(omap: ObstacleMap, robot_xy: tuple[float, float],
                 config: FrontierConfig) -> list[Frontier]:
    """Frontiers of a map at a pose: the one extraction both implementations use."""
    return extract_frontiers(omap, robot_xy, config)


def candidate_of(entry: MemoryEntry) -> Candidate:
    """A memory entry as the agent sees it."""
    p = entry.position
    return Candidate(entry.id, entry.label, (float(p[0]), float(p[1]), float(p[2])),
                     float(entry.confidence))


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

    def candidates(self, terms: Sequence[str]) -> list[Candidate]:
        """The memory's word-boundary query for the goal (first term) and its synonyms."""
        if not terms:
            return []
        result = self.memory.query(terms[0], terms[1:])
        return [candidate_of(e) for e in sorted(result.entries, key=lambda e: e.id)]

    def remembered_objects(self) -> list[RememberedObject]:
        """((x, y), label) of every entry, by id."""
        return [((float(e.position[0]), float(e.position[1])), e.label)
                for e in self.memory.entries()]

    def remove_entry(self, entry_id: int) -> bool:
        """Remove from the memory store."""
        return self.memory.remove(entry_id)


class MirrorWorldView:
    """:class:`WorldView` over copies of what the ROS graph publishes (navigation node).

    The map arrives as an occupancy export (rebuilt with ``ObstacleMap.from_occupancy``;
    its version is bumped per update so the follower notices changes), frontiers as the
    mapping node extracted them at that frame, and memory entries without crops. Removed
    entries stay filtered out even if a memory update that predates the removal arrives
    later; ``on_remove`` forwards the removal to the memory node.
    """

    def __init__(self, map_config: ObstacleMapConfig,
                 on_remove: Callable[[int], None] | None = None) -> None:
        self.map_config = map_config
        self.on_remove = on_remove
        self._map = ObstacleMap(map_config)
        self._versions = 0
        self._frontiers: list[Frontier] = []
        self._entries: dict[int, MemoryEntry] = {}
        self._index = LabelIndex()
        self._removed: set[int] = set()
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
        """Replace the memory mirror by a newer publication."""
        self._entries = {e.id: e for e in entries if e.id not in self._removed}
        self._index = LabelIndex()
        for e in self._entries.values():
            self._index.add(e.id, e.label)

    def clear_removed(self) -> None:
        """Forget removals (the memory was cleared or another scene loaded)."""
        self._removed.clear()

    def obstacle_map(self) -> ObstacleMap:
        """The latest mirrored map."""
        return self._map

    def frontiers(self, robot_xy: tuple[float, float]) -> list[Frontier]:
        """The mapping node's frontiers of the latest frame (extracted at this pose)."""
        return list(self._frontiers)

    def candidates(self, terms: Sequence[str]) -> list[Candidate]:
        """The memory core's word-boundary query over the mirror."""
        if not terms:
            return []
        result = query(terms[0], terms[1:], self._index, self._entries, self._preprocessor)
        return [candidate_of(e) for e in sorted(result.entries, key=lambda e: e.id)]

    def remembered_objects(self) -> list[RememberedObject]:
        """((x, y), label) of every mirrored entry, by id."""
        return [((float(e.position[0]), float(e.position[1])), e.label)
                for _, e in sorted(self._entries.items())]

    def remove_entry(self, entry_id: int) -> bool:
        """Drop from the mirror at once and ask the memory node to remove it."""
        entry = self._entries.pop(entry_id, None)
        if entry is None:
            return False
        self._removed.add(entry_id)
        self._index.remove(entry_id, entry.label)
        if self.on_remove is not None:
            self.on_remove(entry_id)
        return True
