# One surface of a perceived object (paper Algorithm 1), in the camera optical frame.

uint32 pixel_count                 # a: number of surface pixels
float64 width                      # w [m]: metric extent along the image horizontal
float64 height                     # h [m]: metric extent along the image vertical
geometry_msgs/Vector3 normal_mean  # mu: mean unit normal
geometry_msgs/Vector3 normal_std   # sigma: per-axis standard deviation of the normals
