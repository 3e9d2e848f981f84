# State of the seed 004 virtual spring leg (knee VSEU, hydraulic actuator x_d) under a body on the hip.
# SI units. header.stamp is the simulation time t_k (lockstep).
std_msgs/Header header
string leg

float64 hip_height_m              # hip above the ground = virtual leg length l when in contact
float64 hip_velocity_m_per_s
float64 actuator_m                # x_d, measured actuator displacement
float64 actuator_command_m        # x_d* the plant applied over the last step
float64 knee_angle_rad            # alpha_knee (flexion, knee encoder)
float64 vseu_length_m             # x_l (VSEU potentiometer), Table 2: 0.310-0.380 m
float64 vseu_force_n              # F_sea, eq. (1)
float64 foot_force_n              # F_virtual per leg (foot load cell)
float64 ground_force_n            # ground reaction force summed over the legs
float64 k_virtual_n_per_m         # measured K_virtual = F_virtual / (l_0 - l), eq. (2)
bool in_contact                   # foot on the ground
