# The preprocessed touch signal, published on /tactile/signal for every /tactile/contacts sample
# (paper Sec. II-B-1): raw -> convolved -> binary -> touch state.

uint8 OFF=0       # no touch
uint8 ON=1        # touch that lasted at least the on/onf duration
uint8 ONF=2       # touch that was active only briefly (a segment shorter than the onf duration)
uint8 PENDING=3   # binary active, but not yet long enough to tell ON from ONF

std_msgs/Header header      # stamp: the stamp of the contact sample this was computed from
float64 raw                 # normalised active-zone count in [0, 1]
float64 convolved           # raw filtered causally by the first half of a Gaussian window
bool binary                 # convolved > threshold
uint8 touch_state           # OFF, ON or PENDING for the segment in progress (ONF only in retrospect)
float64 segment_duration    # [s] time since binary last changed
bool palm_contact           # palm zone active in this sample (input of the palmar grasp reflex)
