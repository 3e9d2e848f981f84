# Desired actuator output force for one joint (overrides the node's built-in reference profile).
std_msgs/Header header
string joint
float64 force_n
