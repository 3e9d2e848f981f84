# A chained lockstep graph: force_reference -> sea_controller -> plant. Each node answers t_k with outputs
# stamped t_k and waits for its upstream input stamped t_k, so the run equals default.yaml's message for
# message (tests/tests/sea_loop.rs checks it).
launch:
  - arg: {name: sim_duration_s, default: "10.0"}
  - node:
      exec: plant_simulator
      name: plant
      namespace: /sea
      on_exit: shutdown
      param:
        - {name: sim_duration_s, value: $(var sim_duration_s)}
        - {name: lockstep.startup_min_ready, value: 2}
  - node:
      exec: force_reference_node
      name: force_reference
      namespace: /sea
  - node:
      exec: sea_impedance_node
      name: sea_controller
      namespace: /sea
      param:
        - {name: reference_source, value: upstream}
duration_s: 120.0
