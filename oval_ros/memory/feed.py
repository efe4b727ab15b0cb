"""A subscriber's copy of the memory, kept from snapshots and changes (no ROS).

The memory node publishes what changed with every frame it integrates (``memory/changes``:
the entries inserted or updated and the ids removed, a revision number) and, less often,
the whole memory (``memory/entries``, latched, for late subscribers). The two come on
different topics, so their order of arrival is not their order of publication. A
:class:`MemoryFeed` turns them back into one consistent sequence:

- an update carries the publishing process's ``session`` (random at each start) and the
  ``revision`` the memory is at after it; a change applies to revision - 1 exactly;
- a snapshot (or a change that replaced the whole memory: a scene loaded or cleared) at a
  revision not older than the copy's replaces the copy; one from another session always
  does (the memory node restarted);
- a change that comes early (a gap before it) waits, up to ``max_pending`` of them, and is
  applied once the gap is filled by the missing change or a snapshot; older ones are
  dropped as already applied.

The copy is never a mix of two revisions: what :meth:`MemoryFeed.offer` reports as applied
is the memory as it was at the stamps it returns.
"""

from __future__ import annotations

from dataclasses import dataclass

from oval_ros.memory.entry import MemoryEntry


@dataclass(frozen=True)
class MemoryUpdate:
    """One publication of the memory node.

    Args:
        session: the publishing process (random at each start).
        revision: the memory's revision after this update.
        full: ``entries`` is the whole memory (a snapshot, or a change that replaced it).
        stamp: the stamp of the newest frame integrated (ns).
        entries: the whole memory (``full``) or the entries inserted or updated.
        removed: ids removed since revision - 1 (not ``full``).
    """

    session: int
    revision: int
    full: bool
    stamp: int
    entries: tuple[MemoryEntry, ...]
    removed: tuple[int, ...] = ()


class MemoryFeed:
    """The copy of the memory a subscriber keeps, by entry id."""

    def __init__(self, max_pending: int = 256) -> None:
        if max_pending < 1:
            raise ValueError("max_pending must be >= 1")
        self.max_pending = max_pending
        self.entries: dict[int, MemoryEntry] = {}
        self.session: int | None = None
        self.revision = -1
        self.stamp = -1  # of the newest update applied
        self._pending: dict[tuple[int, int], MemoryUpdate] = {}
        self.dropped = 0  # changes given up (the pending buffer overflowed)

    @property
    def synced(self) -> bool:
        """Whether the copy holds a whole memory (a snapshot has been applied)."""
        return self.session is not None

    def offer(self, update: MemoryUpdate) -> list[MemoryUpdate]:
        """Take one publication; returns the updates applied by it, in order (none when it
        was old, or waits for a missing change)."""
        if update.session == self.session:
            if update.revision <= self.revision:
                return []  # already in the copy
            if not update.full and update.revision != self.revision + 1:
                self._hold(update)
                return []
        elif not update.full:
            self._hold(update)  # its session's snapshot may still come
            return []
        applied = [self._apply(update)]
        session = update.session
        while (nxt := self._pending.pop((session, self.revision + 1), None)) is not None:
            applied.append(self._apply(nxt))
        # What is left of this session is older than the copy; other sessions' changes
        # wait for their snapshot.
        self._pending = {k: u for k, u in self._pending.items()
                         if k[0] != session or k[1] > self.revision}
        return applied

    def _hold(self, update: MemoryUpdate) -> None:
        self._pending[(update.session, update.revision)] = update
        while len(self._pending) > self.max_pending:
            del self._pending[min(self._pending, key=lambda k: self._pending[k].stamp)]
            self.dropped += 1

    def _apply(self, update: MemoryUpdate) -> MemoryUpdate:
        if update.full:
            self.entries = {e.id: e for e in update.entries}
        else:
            for entry_id in update.removed:
                self.entries.pop(entry_id, None)
            for e in update.entries:
                self.entries[e.id] = e
        # The frame the memory is at: in revision order, so after a source's time began
        # again (a restarted simulator) it goes back with it.
        self.stamp = update.stamp
        self.session, self.revision = update.session, update.revision
        return update
