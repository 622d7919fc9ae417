# An effect category discovered by the 2-level channel-based clustering (paper Algorithm 2).
uint32 id
string label                       # report label ("grasped", ...) or ''
float64[] prototype                # mean effect vector of the category's members
uint32 member_count
string[] channel_clusters          # per channel ("visibility:1", "tactile:0", ...) the sub-cluster
