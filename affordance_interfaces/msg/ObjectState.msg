# Ground-truth state of a simulated object (sim only; hardware has no such source).

string SHAPE_BOX=box
string SHAPE_CYLINDER=cylinder
string SHAPE_SPHERE=sphere
string STATUS_ON_TABLE=on_table
string STATUS_FALLEN=fallen
string STATUS_IN_HAND=in_hand
string STATUS_MOVING=moving

uint32 id
string shape
float64[] dimensions               # [m] box: x, y, z; cylinder: diameter, height; sphere: diameter
geometry_msgs/Pose pose            # world frame
geometry_msgs/Vector3 linear_velocity   # [m/s]
string status                      # STATUS_*
