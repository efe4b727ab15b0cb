# The memory, or what changed in it. On memory/entries (latched): the whole memory
# (full: true), published after a change at most every snapshot_period, and at once after a
# clear, a load or a removal. On memory/changes: what each integrated frame changed
# (full: false; full: true when the whole memory was replaced), one message per frame even
# when nothing changed, so that a subscriber knows the frame was integrated. A subscriber's
# copy follows revisions: see oval_ros/memory/feed.py.
std_msgs/Header header
# The publishing process, random at each start: revisions count within one session.
uint64 session
# The memory's revision after this message; a change (full: false) applies to revision - 1.
uint64 revision
# true: entries is the whole memory; false: the entries inserted or updated since
# revision - 1, and removed_ids the entries gone since then.
bool full
MemoryEntry[] entries
uint64[] removed_ids
