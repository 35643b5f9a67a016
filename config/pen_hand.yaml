# The one parameter file of the pen-wiggling hand.
#
# Read by every node (`--ros-args --params-file config/pen_hand.yaml`) and by the
# in-process runner alike (pen_common.core.params.load_config).  ROS 2 form: `/**`
# applies to every node, the other sections to the node of that name.
# SI units throughout.  Each value says its unit and its source:
#   [T1]      study Table 1            [§x.y]  study section      [eq x.y]  study equation
#   [A-name]  a named assumption; its rationale is in docs/model.md, "Assumptions".
# Every key must be present, once; unknown keys are refused.  Each parameter is declared
# (type, unit, allowed range, source, live or start-up only) in
# src/pen_common/pen_common/core/sections.py; the table of all: docs/reference/parameters.md.

/**:
  ros__parameters:
    use_sim_time: true
    # --- what every node knows of the world (section 4: the estimator knows the
    # pen's and fingers' dimensions, mass and inertia) ---
    gravity: 9.81                 # m/s^2, along -y [§2.1]
    pen:
      length: 0.132               # m [§2]
      width: 0.008                # m, w: diameter of the pen [§2]
      mass: 0.0045                # kg, m_p [T1] 4.5 g
      inertia: 7.0999e-06         # kg m^2, I_z,p [T1] 7099.9 g mm^2
      end_radius: 0.0             # m, rho: corners of the pen's outline rounded by this; 0 = flat ends with sharp
                                  # corners (the study's cylinder [§2]), w/2 = hemispherical caps [A-pen-ends]
    finger:
      mass: 0.0163                # kg, m_f: whole finger moved by the prismatic joint [T1] 16.3 g
      inertia: 1.6517e-06         # kg m^2, about the finger's own z axis [T1] 1651.7 g mm^2
      tip_radius: 0.00889         # m, d: fingertip radius [§2] 8.89 mm
    base:
      inertia: 1.7584e-05         # kg m^2, wrist base about z0 [T1] 17584.0 g mm^2
    timing:
      physics_step: 2.0e-05       # s, fixed integrator step [A-step]: the closed loop within 0.1 % of dt/2 (scripts/convergence_study.py)
      sensor_period: 0.01         # s, T_s: mechanoreceptor sampling, 100 Hz [§4.1]
      control_period: 0.01        # s, estimator + controller update period [A-timing]
      locate_events: true         # locate contact begin/end and stick/slip switches inside the physics step
                                  # (false: at whole steps, as before issue 10) [A-events]

pen_sim:
  ros__parameters:
    contact:
      stiffness: 200000.0         # N/m^a, k [§2.2.1] k = 2e5
      exponent: 1.5               # a: Hertz-like geometry exponent [A-exponent]; reproduces delta* of eq 5.6
      restitution: 0.2            # epsilon [A-restitution], nominal in the default set r14-000065 [A-front] (round 1 fitted 0.445511 [A-calibrated])
      beta_from_restitution: true # derive beta from epsilon: beta(1+eps) = ln((1+beta)/(1-beta*eps)) [A-beta]
      inverse_restitution: 4.9192 # beta, used only when beta_from_restitution is false [eq 2.2]; = beta(epsilon) to 4 decimals
      approach_speed_floor: 0.01  # m/s, lower bound of delta_dot_minus [A-approach-floor]
      approach_speed_memory: per_event  # delta_dot_minus of eq 2.2: per_event = set once when the contact begins
                                  # (the study's reading); per_compression = refreshed at each new compression [A-approach-memory]
    friction:
      enabled: true               # false: frictionless contacts (energy tests)
      mu_static: 1.1961645182635994 # mu_s [A-front] fitted, the default set r14-000065 (first 0.5 [A-mu-static]; round 1: 0.874667 [A-calibrated])
      mu_dynamic: 0.3             # mu_d [A-mu-dynamic]; with a = 1.5 gives delta* = 5.2e-5 m (eq 5.6)
      stick_stiffness: 2000.0     # N/m, K_s [A-stick-stiffness], nominal in r14-000065 [A-front] (round 1: 5312.45 [A-calibrated])
      stick_damping: 100.0        # s/m, eta [A-stick-damping], nominal in r14-000065 [A-front] (round 1: 880.771 [A-calibrated])
      smoothing: 100000.0         # 1/m, gamma in tanh(gamma s_x) [A-smoothing], nominal in r14-000065 [A-front] (round 1: 12612 [A-calibrated])
      damping_exponent_max: 2.0   # bound on |eta tanh(gamma s_x) v_x| in eq 2.3 [A-exp-bound]
      stick_velocity: 0.001       # m/s, v_lim: sliding -> adhesion below it [§2.2.2.2] ~1e-3
      restick: after_reversal     # after a break-away below v_lim: stick again once the slip reverses or has
                                  # passed v_lim (at_once: Fig 2.3 literally, chatters at the step's rate) [A-restick]
    hand:
      locked: false               # true: wrist and fingers held still (section 4.3 drop)
      servo:                      # eq 5.1, run by the hand at the physics rate [A-timing]
        center_stiffness: 729.0   # N/m, K_p,f [eq 5.2]
        center_damping: 10.4      # N s/m, K_d,f [§5.1]
        finger_damping: 10.0      # N s/m, K_v,f [§5.1]
        center_ref: 0.0           # m, r_r: finger centre-point reference [§5.1]
      effort_limit:               # the hand's driver refuses a command beyond these and holds the last good one [A-effort-limit]
        wrist: 10.0               # N m, largest |T| accepted: 700x the default run's largest, 1.8x the study's K_T = 10 losing the pen
        finger: 1000.0            # N, largest |F|, |F'| accepted: 1000x the default run's largest, 3x K_T = 10 losing the pen
      command_delay_samples: 0    # outbound (motor) delay in sensor periods [§7.2]
      command_delay_jitter: none  # extra delay drawn per command: none, uniform or histogram [A-jitter]
      command_delay_jitter_max_samples: 0   # uniform: 0..this many extra sensor periods [A-jitter]
      command_delay_histogram: [1.0]        # histogram: weights of 0, 1, 2, ... extra periods [A-jitter]
      command_delay_seed: 2                 # seed of the outbound jitter draws [A-jitter]
      command_playout: adaptive   # the hand applies each command at its stamp + the largest age seen lately
                                  # (a jitter buffer; same as 'newest' when the delay is steady) [A-playout]
      command_playout_window: 1.0 # s, age history of the adaptive playout [A-playout]
      command_playout_quantile: 0.9   # the playout waits for this quantile of the recent ages [A-playout]
      realtime_playout_min: 0.03      # s, real time only: no command applied sooner than this after its stamp
                                      # (absorbs the pipeline's short stalls on a busy machine) [A-playout]
    initial:                      # the pen starts at the origin, mass centre on z0 [§5.4]
      pen_x: 0.0                  # m
      pen_y: 0.0                  # m
      pen_angle: 0.0              # rad, q
      wrist_angle: 0.0            # rad, theta
      finger_upper: 0.01281       # m, r  = d + w/2 - delta_r  (fingers just pressing) [A-initial]
      finger_lower: 0.01281       # m, r' = d + w/2 - delta_r, measured along -y2 [A-r-prime]
    lost:
      max_distance: 0.07          # m, beyond L/2 + fingertip reach no contact can touch the pen [A-lost]
      max_no_contact_time: 0.1    # s, no finger touching the pen this long = lost [A-lost]

pen_sensors:
  ros__parameters:
    force_threshold: 0.0          # N, a contact is felt when F_n exceeds it [§4]
    noise:                        # Gaussian, standard deviations, off by default [A-noise]
      seed: 0
      angle: 0.0                  # rad, on alpha, alpha'
      angle_rate: 0.0             # rad/s
      force: 0.0                  # N, on each force component
      position: 0.0               # m, on r, r'
      velocity: 0.0               # m/s, on r_dot, r'_dot
      wrist_angle: 0.0            # rad
      wrist_rate: 0.0             # rad/s
    quantization:                 # step of each channel; 0 = none
      angle: 0.0                  # rad
      force: 0.0                  # N
      position: 0.0               # m
    delay_samples: 0              # inbound (sensory) delay in whole sensor periods [§7.2]
    delay_jitter: none            # extra delay drawn per sample: none, uniform or histogram [A-jitter]
    delay_jitter_max_samples: 0   # uniform: 0..this many extra sensor periods [A-jitter]
    delay_histogram: [1.0]        # histogram: weights of 0, 1, 2, ... extra periods [A-jitter]
    delay_seed: 1                 # seed of the inbound jitter draws [A-jitter]

pen_estimator:
  ros__parameters:
    min_force_difference: 0.001   # N, |F_n - F_n'| below which eq 4.12 is not solved [A-symmetric-grasp]
    acceleration_instant: end     # end: eq 4.3's q̈ is the one at t_k, as the study reads it [eq 4.3]; midpoint: at t_k - T_s/2, eq 4.10 solved with the mean of this and the previous sample's forces and angle [A-estimator-midpoint]
    hold_offset_when_unsolvable: false  # false: eq 4.12 unsolvable -> hold ŝ', off the pen -> clamp at ±L/2 [A-symmetric-grasp]; true: hold the last offset of M along the pen instead [A-estimator-midpoint]

pen_controller:
  ros__parameters:
    kind: study                   # study: eqs 5.3 + 5.10 as the study gives them; predictive: delay-tolerant [A-predictive]
    grasp:
      penetration_ref: 8.0e-05    # m, delta_r [eq 5.3, §5.2]
      gain: 2630.0                # N/m, K_p,delta [eq 5.7]
    manipulation:
      stiffness: 0.002            # N m/rad, K_T [A-KT], nominal in r14-000065 [A-front] (round 1: 0.00307651 [A-calibrated]; the study's 10 loses the pen in 0.13 s, scripts/kt_sweep.py)
      damping: 0.00038176227729132847 # N m s/rad, D_T [A-front] fitted, the default set r14-000065 (first 1e-4 [A-KT]; round 1: 4.15535e-4 [A-calibrated]; the study's 0 lets q grow until lost)
      # readings of eq 5.10 where the study's text leaves room [A-readings]; these four are the literal reading
      feedback: pen               # pen: T fed back q̂ (eq 5.10 as written); wrist: θ̂ (collocated servo); blend: w q̂ + (1-w) θ̂
      blend_weight: 1.0           # w, used when feedback = blend [A-readings]
      rate_reference: true        # true: D_T (q̇_r - rate) as eq 5.10; false: -D_T rate alone (a plain PD servo) [A-readings]
      gain_units: N_m_per_rad     # unit of stiffness/damping above: N_m_per_rad (SI) or N_mm_per_rad (x 1e-3) [A-readings]
      rate: sampled               # sampled: once per control period, held; continuous: every physics step on the latest sample (in process only) [A-readings]
    reference:
      amplitude: 0.7              # rad, A [§5.4]
      frequency: 19.0             # rad/s, omega [§5.4]
    finger_servo:                 # eq 5.1 in the controller instead of the hand: timing study only [A-timing]
      enabled: false              # false: the hand's servo (pen_sim.hand.servo) runs eq 5.1
      center_stiffness: 729.0     # N/m, K_p,f [eq 5.2]
      center_damping: 10.4        # N s/m, K_d,f [§5.1]
      finger_damping: 10.0        # N s/m, K_v,f [§5.1]
    predictive:                   # the delay-tolerant controller (kind: predictive); docs/model.md [A-predictive]
      mu_dynamic: 0.3                 # assumed dynamic friction coefficient μ_d (eq 5.5) [A-predictive]
      squeeze_factor: 2.0             # σ: safety factor on eq 5.5's normal force [A-predictive]
      contact_stiffness: 200000.0     # N/m^a, k of eq 2.1 (assumed) [A-predictive]
      contact_exponent: 1.5           # a of eq 2.1 (assumed) [A-predictive]
      grasp_gain: 500.0               # N/m, K_g: penetration correction [A-predictive]
      motor_latency: 0.05             # s, τ_m: assumed outbound latency [A-predictive]
      hold_lead: 0.5                  # λ: fraction of the control period added for the hold [A-predictive]
      stiffness: 0.00307651           # N m/rad, K_T (eq 5.10, calibrated) [A-predictive]
      damping: 0.000415535            # N m s/rad, D_T (eq 5.10, calibrated) [A-predictive]
      wrist_damping: 0.0004           # N m s/rad, D_θ on the predicted wrist rate [A-predictive]
      wrist_stiffness: 0.0            # N m/rad, K_θ on the predicted wrist angle [A-predictive]
      wrist_ratio: 0.7                # ρ: the wrist damping acts on θ̇_p - ρ q̇_r(t*) [A-predictive]
      coupling_damping: 0.00014       # N m s/rad, c_c of the forward model [A-predictive]
      coupling_scale: 1.0             # multiplier on the eq 6.6 rolling stiffness k_c [A-predictive]
      ramp_time: 0.5                  # s, the reference amplitude rises smoothly from 0 over this (0: none) [A-predictive]
      latency_search: 0.25            # s, identify τ_m online among 0, T_s, ... up to this (0: off, use τ_m) [A-predictive]
      latency_memory: 0.5             # s, time constant of the identifier's error average [A-predictive]
      latency_warmup: 0.2             # s, the prior τ_m is used until this much data has been seen [A-predictive]
      rate_filter: 0.0                # s, low-pass time constant on the sensed rates (0: off) [A-predictive]
      max_horizon: 0.3                # s, longest prediction [A-predictive]
      model_step: 0.001               # s, forward-model integration step [A-predictive]
      max_squeeze: 1.0                # N, bound on the closing force per finger [A-predictive]

pen_hand:
  ros__parameters:
    duration: 5.0                 # s of simulated time per run [§6.2]
    runaway:                      # a state beyond these ran away: reported as such, exit 1 [A-runaway]
      max_pen_angle: 6.283185307  # rad, |q|: a full turn of the pen
      max_wrist_speed: 100.0      # rad/s, |theta_dot|: 7.5x the default run's 13.2 rad/s
