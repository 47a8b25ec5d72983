# Health counters of a node of the arm graph, published periodically (and latched).

std_msgs/Header header
string node                     # node name
string[] names                  # counter names, e.g. accepted, rejected_nonfinite, late_cycles
uint64[] values                 # counter values, same order as names
string last_rejection           # human-readable reason for the most recent rejected input
