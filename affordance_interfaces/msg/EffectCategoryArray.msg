# The effect categories of the current model (latched).
std_msgs/Header header
EffectCategory[] categories
