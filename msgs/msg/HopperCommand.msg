# Command from the Raibert hop controller to the hopper plant. header.stamp is the t_k of the
# HopperState it answers (lockstep contract). The AMASC knee motor is driven separately by the
# AMASC set-point law (AmascCommand on knee/command); ideal_* are used only by the ideal knee.
std_msgs/Header header

float64 hip_torque_n_m                    # on the leg (reaction on the body), + swings the foot forward
float64 ideal_stiffness_n_per_m           # ideal knee k (applied instantly)
float64 ideal_setpoint_m                  # ideal knee set-point s

string phase                              # flight | compression | thrust (controller, for logs)
float64 knee_stiffness_n_per_m            # K* the controller asks (AMASC: via knee/impedance)
float64 knee_setpoint_m                   # x2* the controller asks
float64 leg_angle_target_rad              # foot-placement target in flight
float64 energy_request_j                  # Delta E asked at the last bottom (seed 001 §4.3)
float64 commanded_speed_m_per_s           # v* in force
float64 commanded_apex_height_m           # apex height in force
uint64 hops                               # completed lift-offs
