# One object perceived in a range image, with its flat feature vector.

uint8 MAX_SURFACES=3

uint32 id                          # connected-component label within this frame
float64 visibility                 # 1 = visible, 0 = not (first entry of features)
geometry_msgs/Point position       # [m] centre of the object's points, in the header frame
uint32 pixel_count                 # object pixels after filtering
SurfaceFeatures[] surfaces         # up to MAX_SURFACES, in the deterministic feature order
float64[] features                 # flat vector: visibility, position (3), then per surface
                                   # (a, w, h, mu (3), sigma (3)), zero-padded to MAX_SURFACES
