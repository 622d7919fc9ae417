# Hand kinematics and grasp-reflex state, published by motion_controller on /hand/state.

uint8 DIRECTION_NONE=0            # hand at rest
uint8 DIRECTION_TOWARDS_OBJECT=1  # reaching out
uint8 DIRECTION_TOWARDS_SELF=2    # pulling back

std_msgs/Header header            # frame_id: frame of velocity (robot base)
float64 speed                     # [m/s] Cartesian speed of the palm
geometry_msgs/Vector3 velocity    # [m/s] palm linear velocity
uint8 direction
bool reflex_enabled               # palmar grasp reflex armed
bool reflex_triggered             # fingers closing/closed because the palm felt contact
float64 closure                   # 0 = open hand .. 1 = clenched fist
string behavior                   # behaviour being executed, '' when idle
uint32 execution_id               # id of that execution, 0 when idle
