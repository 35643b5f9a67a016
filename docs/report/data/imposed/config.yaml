/**:
  ros__parameters:
    use_sim_time: true
    gravity: 9.81
    pen:
      length: 0.132
      width: 0.008
      mass: 0.0045
      inertia: 7.0999e-06
      end_radius: 0.0
    finger:
      mass: 0.0163
      inertia: 1.6517e-06
      tip_radius: 0.00889
    base:
      inertia: 1.7584e-05
    timing:
      physics_step: 2.0e-05
      sensor_period: 0.01
      control_period: 0.01
      locate_events: true
pen_sim:
  ros__parameters:
    contact:
      stiffness: 200000.0
      exponent: 1.5
      restitution: 0.2
      beta_from_restitution: true
      inverse_restitution: 1.7558
      approach_speed_floor: 0.01
      approach_speed_memory: per_event
    friction:
      enabled: true
      mu_static: 1.1961645182635994
      mu_dynamic: 0.3
      stick_stiffness: 2000.0
      stick_damping: 100.0
      smoothing: 100000.0
      damping_exponent_max: 2.0
      stick_velocity: 0.001
      restick: after_reversal
    hand:
      locked: false
      servo:
        center_stiffness: 729.0
        center_damping: 10.4
        finger_damping: 10.0
        center_ref: 0.0
      effort_limit:
        wrist: 10.0
        finger: 1000.0
      command_delay_samples: 0
      command_delay_jitter: none
      command_delay_jitter_max_samples: 0
      command_delay_histogram:
      - 1.0
      command_delay_seed: 2
      command_playout: adaptive
      command_playout_window: 1.0
      realtime_playout_min: 0.03
      command_playout_quantile: 0.9
    initial:
      pen_x: 0.0
      pen_y: 0.0
      pen_angle: 0.0
      wrist_angle: 0.0
      finger_upper: 0.01281
      finger_lower: 0.01281
    lost:
      max_distance: 0.07
      max_no_contact_time: 0.1
pen_sensors:
  ros__parameters:
    force_threshold: 0.0
    noise:
      seed: 0
      angle: 0.0
      angle_rate: 0.0
      force: 0.0
      position: 0.0
      velocity: 0.0
      wrist_angle: 0.0
      wrist_rate: 0.0
    quantization:
      angle: 0.0
      force: 0.0
      position: 0.0
    delay_samples: 0
    delay_jitter: none
    delay_jitter_max_samples: 0
    delay_histogram:
    - 1.0
    delay_seed: 1
pen_estimator:
  ros__parameters:
    min_force_difference: 0.001
    acceleration_instant: end
    hold_offset_when_unsolvable: false
pen_controller:
  ros__parameters:
    kind: study
    grasp:
      penetration_ref: 8.0e-05
      gain: 2630.0
    manipulation:
      stiffness: 0.002
      damping: 0.00038176227729132847
      feedback: pen
      blend_weight: 1.0
      rate_reference: true
      gain_units: N_m_per_rad
      rate: sampled
    reference: {}
    finger_servo:
      enabled: false
      center_stiffness: 729.0
      center_damping: 10.4
      finger_damping: 10.0
    predictive:
      mu_dynamic: 0.3
      squeeze_factor: 2.0
      contact_stiffness: 200000.0
      contact_exponent: 1.5
      grasp_gain: 500.0
      motor_latency: 0.05
      hold_lead: 0.5
      stiffness: 0.00307651
      damping: 0.000415535
      wrist_damping: 0.0004
      wrist_stiffness: 0.0
      wrist_ratio: 0.7
      coupling_damping: 0.00014
      coupling_scale: 1.0
      ramp_time: 0.5
      latency_search: 0.25
      latency_memory: 0.5
      latency_warmup: 0.2
      rate_filter: 0.0
      max_horizon: 0.3
      model_step: 0.001
      max_squeeze: 1.0
pen_hand:
  ros__parameters:
    runaway:
      max_pen_angle: 6.283185307
      max_wrist_speed: 100.0
