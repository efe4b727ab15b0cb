# The whole memory, published on change.
std_msgs/Header header
MemoryEntry[] entries
