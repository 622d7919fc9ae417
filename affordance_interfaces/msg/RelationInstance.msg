# One Phase II trial: the <effect, entity, behaviour> relation instance the learner consumes.

std_msgs/Header header
uint32 trial_id
string behavior                    # executed primitive name
float64[] parameters               # its parameter vector alpha
float64[] features_before          # entity features f0 before acting (tactile C first)
float64[] features_after           # entity features after acting
float64[] effect                   # features_after - features_before
string object_shape                # "perfect object information" (sim only, '' on hardware)
float64[] object_dimensions        # [m] (sim only, empty on hardware)
