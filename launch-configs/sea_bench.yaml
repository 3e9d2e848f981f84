# The seed 003 test bench: the Bowden-cable SEA (fixed output) and its impedance controller, in lockstep.
# Every experiment of issue 5 that runs the SEA through the stack is this file with other args:
#   tendon launch launch-configs/sea_bench.yaml spring:=low bend_angle_rad:=3.14159 mode:=force \
#       excitation:=multisine excitation_target:=force_reference excitation_rms:=20.0 f_max_hz:=30.0
# (inside a private network namespace: scripts/in-netns.sh).
# Across hosts (docs/architecture.md, "Deployment across hosts"): run the same file once per host,
#   tendon launch launch-configs/sea_bench.yaml --host robot controller_host:=pc record_host:=laptop
# on the robot, with --host pc and --host laptop on the others; without --host every node runs here.
# Friction on = the capstan/Stribeck Bowden model of sim_plant::SeaEffects::bowden (bend 1.5708 = the 90°/0.8 m standard course,
# 3.14159 = the 180°/0.4 m excessive one; 0 = friction off). Output impedance (§4.3.3, imposed motion):
#   tendon launch launch-configs/sea_bench.yaml mode:=zero_force excitation:=none load:=imposed imposed_output:=multisine
launch:
  - arg: {name: record, default: "true"}
  - arg: {name: plant_host, default: robot}                # host: keys (used only with --host)
  - arg: {name: controller_host, default: robot}
  - arg: {name: record_host, default: robot}
  - arg: {name: bag_dir, default: ../bags/}
  - arg: {name: sim_duration_s, default: "12.0"}
  - arg: {name: spring, default: medium}                  # high | medium | low (seed 003 Table 1)
  - arg: {name: bend_angle_rad, default: "1.5708"}        # Bowden course bend (capstan friction); 0 = off
  - arg: {name: static_friction_ratio, default: "1.3"}     # stick: F_S / F_C (1 = no stiction)
  - arg: {name: friction_velocity_scale, default: "0.002"} # v_eps of the regularised friction, m/s
  - arg: {name: mode, default: force}                     # force | stiffness | zero_force | open_loop
  - arg: {name: stiffness_n_per_m, default: "10000.0"}
  - arg: {name: damping_n_s_per_m, default: "50.0"}
  - arg: {name: excitation, default: multisine}           # none | multisine | sine
  - arg: {name: excitation_target, default: force_reference}  # force_reference (N) | motor_command (V)
  - arg: {name: excitation_rms, default: "20.0"}
  - arg: {name: f_max_hz, default: "30.0"}
  - arg: {name: amplitude, default: "40.0"}
  - arg: {name: frequency_hz, default: "2.0"}
  - arg: {name: kp_v_per_m, default: "12868.0"}           # default_gains_medium_spring (ZN, sea-control README)
  - arg: {name: ki_v_per_m_s, default: "293300.0"}
  - arg: {name: kd_v_s_per_m, default: "85.5"}
  - arg: {name: spring_stiffness_n_per_m, default: "70600.0"}  # c_s the controller assumes (must match spring)
  # Output load: clamped (fixed output, §4.3.2) | imposed (x3(t) moved from outside, §4.3.3 "by hand").
  # imposed needs imposed_output:=sine|multisine (plant_simulator's imposed_output.*; off = none).
  - arg: {name: load, default: clamped}
  - arg: {name: imposed_output, default: "off"}            # off | sine | multisine (0.7-4 Hz band, hand-like)
  - arg: {name: imposed_amplitude_m, default: "0.005"}     # peak |x3| on the 0.047 m disk (5 mm ≈ 6°)
  - arg: {name: imposed_frequency_hz, default: "4.0"}      # sine
  - arg: {name: imposed_f_min_hz, default: "0.7"}          # multisine band
  - arg: {name: imposed_f_max_hz, default: "4.0"}
  - node:
      exec: plant_simulator
      name: plant
      namespace: /sea
      host: $(var plant_host)
      on_exit: shutdown
      param:
        - {name: mode, value: lockstep}
        - {name: plant_rate_hz, value: 5000.0}
        - {name: publish_rate_hz, value: 1000.0}
        - {name: command_rate_hz, value: 1000.0}
        - {name: clock_rate_hz, value: 100.0}
        - {name: sim_duration_s, value: $(var sim_duration_s)}
        - {name: sea.spring_stiffness_n_per_m, value: $(var spring)}
        - {name: sea.effects.cable_bend_angle_rad, value: $(var bend_angle_rad)}
        - {name: sea.effects.static_friction_ratio, value: $(var static_friction_ratio)}
        - {name: sea.effects.coulomb_velocity_scale_m_per_s, value: $(var friction_velocity_scale)}
        - {name: lockstep.safe_command, value: hold_last}
        - {name: sea.load.kind, value: $(var load)}
        - {name: imposed_output.kind, value: $(var imposed_output)}
        - {name: imposed_output.amplitude_m, value: $(var imposed_amplitude_m)}
        - {name: imposed_output.frequency_hz, value: $(var imposed_frequency_hz)}
        - {name: imposed_output.f_min_hz, value: $(var imposed_f_min_hz)}
        - {name: imposed_output.f_max_hz, value: $(var imposed_f_max_hz)}
  - node:
      exec: sea_impedance_node
      name: sea_controller
      namespace: /sea
      host: $(var controller_host)
      param:
        - {name: rate_hz, value: 1000.0}
        - {name: mode, value: $(var mode)}
        - {name: impedance.stiffness_n_per_m, value: $(var stiffness_n_per_m)}
        - {name: impedance.damping_n_s_per_m, value: $(var damping_n_s_per_m)}
        - {name: excitation.kind, value: $(var excitation)}
        - {name: excitation.target, value: $(var excitation_target)}
        - {name: excitation.rms, value: $(var excitation_rms)}
        - {name: excitation.f_max_hz, value: $(var f_max_hz)}
        - {name: excitation.amplitude, value: $(var amplitude)}
        - {name: excitation.frequency_hz, value: $(var frequency_hz)}
        - {name: force_loop.kp_v_per_m, value: $(var kp_v_per_m)}
        - {name: force_loop.ki_v_per_m_s, value: $(var ki_v_per_m_s)}
        - {name: force_loop.kd_v_s_per_m, value: $(var kd_v_s_per_m)}
        - {name: force_loop.spring_stiffness_n_per_m, value: $(var spring_stiffness_n_per_m)}
duration_s: 300.0
record:
  enabled: $(var record)
  host: $(var record_host)
  topics: [/sea/state, /sea/command, /diagnostics]
  output: $(var bag_dir)
