# The seed 004 virtual spring leg: a 70 kg body on two legs (knee VSEU + position-servoed actuator x_d)
# and the variable-stiffness controller (TBA or SFA), in lockstep.
#   tendon launch launch-configs/virtual_leg.yaml                        # standing, K 20 -> 5 -> 20 kN/m (§4.1)
#   tendon launch launch-configs/virtual_leg.yaml scenario:=drop stiffness_source:=phase_profile sim_duration_s:=1.5
#       (§4.2: dropped from 3 cm; 10 kN/m at touchdown, ramp to 20 kN/m over 0.2 s, started by contact;
#        the profile inside virtual_leg_node. The landing through the stiffness scheduler node is
#        launch-configs/virtual_leg_landing.yaml, which experiment virtual_leg_landing runs.)
# (inside a private network namespace: scripts/in-netns.sh). A StiffnessCommand on /leg/stiffness_command
# overrides the schedule/profile from its stamp on.
launch:
  - arg: {name: record, default: "true"}
  - arg: {name: bag_dir, default: ../bags/}
  - arg: {name: sim_duration_s, default: "9.0"}
  - arg: {name: scenario, default: standing}             # standing | drop
  - arg: {name: actuator_start_m, default: "0.03"}       # x_d at t = 0
  - arg: {name: drop_clearance_m, default: "0.03"}       # drop: feet above the ground at t = 0
  - arg: {name: law, default: tba}                       # tba | sfa | position
  - arg: {name: stiffness_source, default: schedule}     # schedule | phase_profile
  - arg: {name: position_setpoint_m, default: "0.04"}    # law position: x_d held here (stiff passive leg)
  - node:
      exec: virtual_leg_plant
      name: plant
      namespace: /leg
      on_exit: shutdown
      param:
        - {name: mode, value: lockstep}
        - {name: plant_rate_hz, value: 5000.0}
        - {name: publish_rate_hz, value: 1000.0}
        - {name: command_rate_hz, value: 1000.0}
        - {name: sim_duration_s, value: $(var sim_duration_s)}
        - {name: scenario, value: $(var scenario)}
        - {name: actuator_start_m, value: $(var actuator_start_m)}
        - {name: drop_clearance_m, value: $(var drop_clearance_m)}
        - {name: leg.body_mass_kg, value: 70.0}
        - {name: leg.legs, value: 2}
  - node:
      exec: virtual_leg_node
      name: leg_controller
      namespace: /leg
      param:
        - {name: rate_hz, value: 1000.0}
        - {name: law, value: $(var law)}
        - {name: position.actuator_setpoint_m, value: $(var position_setpoint_m)}
        - {name: stiffness.source, value: $(var stiffness_source)}
        # §4.1 schedule: 20 kN/m, down to 5 over 3 s, hold, back to 20 over 3 s.
        - {name: stiffness.schedule_times_s, value: [0.0, 1.0, 4.0, 5.0, 8.0]}
        - {name: stiffness.schedule_stiffness_n_per_m, value: [20000.0, 20000.0, 5000.0, 5000.0, 20000.0]}
        # §4.2 phase profile (touchdown -> ramp -> stance), triggered by the foot force.
        - {name: stiffness.phase_profile.touchdown_stiffness_n_per_m, value: 10000.0}
        - {name: stiffness.phase_profile.stance_stiffness_n_per_m, value: 20000.0}
        - {name: stiffness.phase_profile.hold_s, value: 0.0}
        - {name: stiffness.phase_profile.ramp_duration_s, value: 0.2}
        - {name: stiffness.phase_profile.contact_force_threshold_n, value: 30.0}
        - {name: stiffness.phase_profile.liftoff_force_threshold_n, value: 10.0}
duration_s: 300.0
record:
  enabled: $(var record)
  topics: [/leg/state, /leg/command, /diagnostics]
  output: $(var bag_dir)
