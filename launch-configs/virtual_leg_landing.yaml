# The seed 004 landing (§4.2, Figs. 13-14): the 70 kg body dropped onto the two virtual legs, and the
# stiffness scheduler's phase profile in the loop, chained in lockstep:
#   virtual_leg_plant -> stiffness_scheduler_node (profile phase) -> virtual_leg_node (TBA/SFA) -> plant
# The scheduler holds 10 kN/m in flight and at touchdown, and ramps to 20 kN/m over 0.2 s from the
# contact event (ground force >= 30 N), not from a time; the leg controller waits for its K stamped t_k.
#   scripts/in-netns.sh target/release/tendon launch launch-configs/virtual_leg_landing.yaml
#   ... law:=position      (the stiff, position-controlled baseline of Fig. 14: x_d held, K ignored)
# Profile values are the `phase.profile.*` params below. A StiffnessCommand on /leg/stiffness_command
# still overrides the scheduler from its stamp on (virtual_leg_node).
launch:
  - arg: {name: record, default: "true"}
  - arg: {name: bag_dir, default: ../bags/}
  - arg: {name: sim_duration_s, default: "1.5"}
  - arg: {name: actuator_start_m, default: "0.03"}       # x_d at t = 0
  - arg: {name: drop_clearance_m, default: "0.03"}       # feet above the ground at t = 0
  - arg: {name: law, default: tba}                       # tba | sfa | position
  - arg: {name: position_setpoint_m, default: "0.04"}    # law position: x_d held here (stiff passive leg)
  - arg: {name: touchdown_stiffness_n_per_m, default: "10000.0"}
  - arg: {name: stance_stiffness_n_per_m, default: "20000.0"}
  - arg: {name: ramp_duration_s, default: "0.2"}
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
        - {name: scenario, value: drop}
        - {name: actuator_start_m, value: $(var actuator_start_m)}
        - {name: drop_clearance_m, value: $(var drop_clearance_m)}
        - {name: leg.body_mass_kg, value: 70.0}
        - {name: leg.legs, value: 2}
        - {name: lockstep.startup_min_ready, value: 2}   # leg controller and scheduler
  - node:
      exec: stiffness_scheduler_node
      name: stiffness_scheduler
      namespace: /leg
      param:
        - {name: rate_hz, value: 1000.0}
        - {name: profile, value: phase}
        - {name: phase.leg, value: left}
        # §4.2 phase profile (touchdown -> ramp -> stance), triggered by the ground force.
        - {name: phase.profile.touchdown_stiffness_n_per_m, value: $(var touchdown_stiffness_n_per_m)}
        - {name: phase.profile.stance_stiffness_n_per_m, value: $(var stance_stiffness_n_per_m)}
        - {name: phase.profile.hold_s, value: 0.0}
        - {name: phase.profile.ramp_duration_s, value: $(var ramp_duration_s)}
        - {name: phase.profile.contact_force_threshold_n, value: 30.0}
        - {name: phase.profile.liftoff_force_threshold_n, value: 10.0}
  - node:
      exec: virtual_leg_node
      name: leg_controller
      namespace: /leg
      param:
        - {name: rate_hz, value: 1000.0}
        - {name: law, value: $(var law)}
        - {name: position.actuator_setpoint_m, value: $(var position_setpoint_m)}
        - {name: stiffness.source, value: upstream}      # wait for /leg/scheduled_stiffness stamped t_k
duration_s: 300.0
record:
  enabled: $(var record)
  topics: [/leg/state, /leg/command, /leg/scheduled_stiffness, /diagnostics]
  output: $(var bag_dir)
