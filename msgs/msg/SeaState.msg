# State of one Bowden-cable series elastic actuator, seed 003 Fig. 5 (translational
# ideal physical model: all coordinates are cable motion on the joint disk). SI units.
# header.stamp is the simulation time t_k this state belongs to.
std_msgs/Header header
string joint

float64 motor_position_m          # x1, motor mass position
float64 motor_velocity_m_per_s    # dx1/dt (the encoder velocity used by the D term)
float64 output_position_m         # x3, output axis position (0 when clamped)
float64 output_velocity_m_per_s   # dx3/dt
float64 spring_deflection_m       # l, series elastic element deflection (the LVDT signal)
float64 force_n                   # F_a = c_s * l, actuator output force
float64 motor_force_n             # F_m actually applied over the last step (after saturation)
float64 motor_command_v           # u the plant applied over the last step (after any safe-command fallback)
