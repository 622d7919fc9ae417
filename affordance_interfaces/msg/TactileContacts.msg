# One reading of the hand's 16 binary tactile zones: 5 fingers x 3 links + palm.
# Published on /tactile/contacts by the hand driver (or sim_bridge), one message per sample.
# Arrays are parallel and hold exactly NUM_ZONES entries, in the order of zone_names.

uint8 NUM_ZONES=16

std_msgs/Header header   # stamp: time of the reading; frame_id: hand base frame (e.g. "palm")
string[] zone_names      # e.g. thumb_link_1..3, index_link_1..3, ..., little_link_1..3, palm
bool[] contact           # per zone: true while the zone touches something
float64[] force          # per zone: normal force [N], >= 0; all 0 if the sensor gives no force
