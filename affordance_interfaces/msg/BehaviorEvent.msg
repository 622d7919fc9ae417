# Life-cycle event of one behaviour execution, published by motion_controller on /behaviors/events
# so that primitive_discovery and recorders can cut the touch/velocity streams per execution.

uint8 STARTED=0
uint8 PHASE_CHANGED=1
uint8 REFLEX_DISABLED=2
uint8 SUCCEEDED=3
uint8 CANCELED=4
uint8 FAILED=5

std_msgs/Header header
uint32 execution_id
string behavior
float64[] parameters               # as in the ExecuteBehavior goal
bool hand_clenched                 # initial hand state
uint8 event
string phase                       # e.g. "reach", "withdraw", "done"
string detail                      # free text (failure reason, ...)
