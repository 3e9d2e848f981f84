# Actuator set point for the seed 004 virtual leg's position-servoed hydraulic actuator.
# header.stamp is the t_k of the VirtualLegState this command answers (lockstep contract).
std_msgs/Header header
string leg

float64 actuator_setpoint_m       # x_d*, from TBA (eq. 6), SFA (eq. 8) or the position law
float64 stiffness_n_per_m         # the K_virtual the set point was computed for (NaN for the position law)
string law                        # tba | sfa | position
string phase                      # flight | landing | stance | none (phase profile)
