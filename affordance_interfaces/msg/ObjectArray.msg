# All objects perceived in one range image, published on /perception/objects.

std_msgs/Header header             # stamp and frame_id of the depth image it came from
ObjectFeatures[] objects           # empty when nothing is visible
