# A behaviour primitive discovered by segmenting executions at touch-state changes (paper Phase I,
# Table I). Descriptor: initial/final touch, initial/final hand speed quartile ranges, reflex,
# movement direction. Published in a BehaviorPrimitiveArray on /behaviors/primitives.

uint8 DIRECTION_TOWARDS_OBJECT=1
uint8 DIRECTION_TOWARDS_SELF=2
uint8 HAND_OPEN=0
uint8 HAND_CLENCHED=1

string name                        # machine id (e.g. "open_p2"); executable by motion_controller
string label                       # report label ("grasp", ...) or '' — never used by the algorithm
string parent_behavior             # innate behaviour it was cut from, e.g. "swing_hand"
uint8 hand_state                   # initial hand state of the executions it came from
uint8 initial_touch                # TouchState OFF / ON / ONF
uint8 final_touch                  # TouchState OFF / ON / ONF
bool reflex                        # grasp reflex enabled during the segment
uint8 direction                    # DIRECTION_*
VelocityRange initial_velocity     # [m/s] Q1..Q3 of the hand speed at segment start
VelocityRange final_velocity       # [m/s] Q1..Q3 of the hand speed at segment end
VelocityRange parent_speed         # [m/s] Q1..Q3 of the parent's speed parameter V over the
                                   # executions the segments came from (how to execute it)
float64 parent_speed_median        # [m/s] the V the motion_controller uses by default
uint32 segment_count               # number of segments in the group
uint32 execution_count             # number of executions contributing segments
