# The current set of discovered primitives (latched: transient-local durability).
std_msgs/Header header
BehaviorPrimitive[] primitives
