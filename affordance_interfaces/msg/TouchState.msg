# A touch-state segment, published on /tactile/touch_state each time the state changes.
# An ONF segment is known only when it ends, so it is published together with the OFF segment
# that follows it (same header stamp, segment_start of OFF = end of ONF).

uint8 OFF=0
uint8 ON=1
uint8 ONF=2

std_msgs/Header header                   # stamp: time the state was decided
uint8 state                              # state of the segment that begins at segment_start
uint8 previous_state                     # state of the segment before it
builtin_interfaces/Time segment_start    # when the binary signal entered this segment
