# hcas parameters (ROS 2 --params-file format). Table 2 of Wang et al., "A Hierarchical
# Collision Avoidance Architecture for Multiple Fixed-Wing UAVs in an Integrated
# Airspace" (IFAC 2020), plus the values the paper leaves open, each marked "choice".
# The single source of parameter defaults: code never invents one.
/**:
  ros__parameters:
    period_s: 0.1                      # T, control and sampling period [s], in [0.001, 10]
    policy: hierarchical               # hierarchical | dmpc_only (the paper's baseline) | track_only; read by the
                                       # arbiter, and by path_planner and dmpc_controller (which layers exist)
    stepping:                          # how the DDS nodes step (the in-process runner is always lockstep)
      mode: lockstep                   # lockstep: each node waits for its inputs of step k | realtime: wall clock
      timeout_s: 30.0                  # lockstep: an input missing this long is an error naming node, topic, step; at start (both modes) sensing_sim's wait for the arbiters and the recorder [s], at most 3600
      deadline_s: 0.05                 # realtime: the arbiter publishes cmd this long after state(k), with what answered [s], at most 3600
      wait_for_recorder: false         # sensing_sim starts once the recorder subscribed /hcas/recording and exits once it answered the end on /hcas/recorded (hcas launch sets it when recording)
    uav:
      speed_m_s: 19.0                  # V, constant cruise speed [m/s], in [1, 1000]
      max_heading_rate_rad_s: 0.6      # ω_max, |u| bound [rad/s], at most 100 (a node refuses a faster rate)
    perception:                        # what the layers act on from the sensor (choice)
      coast_time_s: 1.0                # a missed object is kept this long, coasted at its last velocity [s]
    regions:
      radius_safe_m: 30.0              # R_s: d ≤ R_s is a collision [m]
      radius_inner_m: 55.0             # R_i: Ω_i = (R_s, R_i] → reactive_guard [m]
      radius_middle_m: 70.0            # R_m: Ω_m = (R_i, R_m] → dmpc_controller [m]
      radius_outer_m: 80.0             # R_o: Ω_o = (R_m, R_o] → path_planner [m]
      radius_detect_m: 100.0           # R_d ≥ R_o: perceptible radius (choice) [m]
    plos:                              # pure pursuit + line of sight (Sujit et al. 2014), choice;
                                       # the path planner tracks with it, the DMPC warm-starts from it
      lookahead_m: 38.0                # δ = 2V/k₁: zero first-order error on circles [m]
      heading_gain_per_s: 1.0          # k₁ [1/s]
      cross_track_gain_rad_per_m_s: 0.02   # k₂ [rad/(m·s)]
      prediction_horizon_s: 5.0        # roll-out published with cmd/track (≥ τ_w) [s], at most 600
    comm:                              # the intent link between UAVs (hcas_stack::comm: the in-process runner's links, each DDS node's end); the paper's is perfect
      loss_probability: 0.0            # each delivery of an intent to a UAV is lost with this probability (seeded), in [0, 1]
      delay_s: 0.0                     # intents arrive this much later than the next step (rounded to steps of T) [s], in [0, 60]
      range_m: 2000.0                  # intents reach the UAVs within this distance of their sender (covers the paper arena) [m]
      max_age_s: 5.0                   # a neighbour whose newest intent received is older than this is forgotten [s], in (0, 600]

/**/sensing_sim:
  ros__parameters:
    sensing:
      probability_outer: 0.70          # detection probability per cycle in Ω_o (and R_o < d ≤ R_d)
      probability_middle: 0.85         # in Ω_m
      probability_inner: 1.0           # in Ω_i and inside R_s
    oracle:                            # the avoidability oracle that judges each failure of a run (hcas_core::avoidability; not a layer)
      hold_s: 10.0                     # an escape must still be clear this long after the failure [s], in [0, 600]
      lookback_s: 30.0                 # an escape starts at most this long before the failure [s], in (0, 600]
      perception_gap_s: 1.0            # a perception gap longer than this starts a new perception episode [s], in [0, 600]

/**/path_planner:
  ros__parameters:
    path_planner:                      # outer layer: sub-targets + cubic B-spline replanning (all choices; see nodes/path_planner/src/replan.rs)
      path_margin_m: 5.0               # blocking: an obstacle's surface within R_s + this of the path ahead [m]
      check_length_m: 200.0            # reference path ahead checked for blocking (> R_d + radius) [m], at most 100000
      clearance_margin_m: 6.0         # a replanned spline keeps surface distance ≥ R_s + this (> path_margin_m) [m]
      subtarget_standoff_m: 1.0        # sub-target circle radius beyond R_s + clearance margin (+ obstacle radius) [m]
      min_subtarget_lead_m: 30.0       # sub-targets less than this ahead of the UAV (station along the path) are dropped [m]
      min_subtarget_gap_m: 20.0        # a sub-target closer than this to the previous waypoint is dropped [m]
      departure_distance_m: 100.0       # the detour leaves the path this far before the first sub-target circle [m]
      rejoin_distance_m: 100.0          # original-path arc from the far end of the last sub-target circle to the rejoin point [m]
      standoff_step_m: 10.0            # standoff added per attempt [m]
      stretch_step_m: 40.0             # per attempt: departure this much earlier, rejoin this much later [m]
      standoff_attempts: 3             # standoffs tried per side
      stretch_attempts: 3              # stretches tried per standoff
      sample_step_m: 0.25              # spline sampling (parameter step) for the checks and the resampled path [m], in [0.01, 100]
      abandon_distance_m: 40.0         # a detour the UAV is farther than this from is abandoned (another layer took it away) [m]
      retry_interval_s: 1.0            # a failed replan is retried after this (sooner if the blockers change) [s], at most 600

/**/dmpc_controller:
  ros__parameters:
    dmpc:                              # distributed MPC, middle layer (all choices; see nodes/dmpc_controller)
      horizon_steps: 30                # N: prediction horizon [steps of T] (N·T = 3 s)
      scp_iterations: 1                # most SCP iterations (QPs) per step: 1, the shifted plan is already close
      scp_tolerance_rad_s: 0.01        # SCP stops once no input moves more than this [rad/s]
      warning_time_s: 3.0              # τ_w: objects that cannot conflict within τ_w get no half-plane [s] (≤ N·T)
      separation_margin_m: 20.0         # neighbour half-planes keep R_s + this between centres [m]
      static_separation_margin_m: 20.0  # static-obstacle half-planes keep R_s + this from the surface [m]
      dynamic_separation_margin_m: 20.0   # dynamic-obstacle half-planes keep R_s + this from the surface (predictions are uncertain) [m]
      neighbour_normal_rotation_rad: 0.349   # 20° CCW tilt of neighbour half-planes: head-on pairs both turn right [rad]
      neighbour_give_way_rotation_max_rad: 1.309  # up to 75° for a converging neighbour ahead-right: pass behind it [rad]
      obstacle_normal_rotation_rad: 0.349    # the same 20° for dynamic obstacles: one deterministic side [rad]
      static_normal_rotation_rad: 0.349      # 20° for buildings, towards the side passed on (right if dead centre): a detour's side is kept [rad]
      max_neighbours: 4                # neighbour half-plane slots per step (the closest get them)
      max_obstacles: 3                 # obstacle half-plane slots per step
      position_weight_per_m2: 1.0      # q_p on |p − r|² [1/m²]
      heading_weight_per_rad2: 10.0    # q_φ on wrap(φ − ψ)² [1/rad²]
      terminal_weight_factor: 10.0     # Q_f = factor · Q at the last step
      input_weight_s2_per_rad2: 10.0   # r_u on (u − u_ref)², u_ref the path's own heading rate [s²/rad²]
      input_rate_weight_s2_per_rad2: 100.0   # r_du on (u_j − u_{j−1})² [s²/rad²]
      slack_weight_per_m2: 10000.0     # w_σ on each squared half-plane slack [1/m²]
      time_budget_s: 1.0               # a step slower than this is invalid (the arbiter falls back); far above
                                       # the ~1 ms solves so that lockstep and in-process runs never depend on
                                       # machine load (a 50 ms budget did, on this shared machine) [s]

/**/conflict_detector:
  ros__parameters:
    conflict_detector:                 # conflict detection by motion prediction (choices)
      inner_radius_m: 70.0             # the method's R_i: Ω_i = (R_s, this] → reactive_guard, Ω_m = (this, R_m] (empty at 70: the DMPC keeps moving conflicts from Ω_o and the early range); the paper's 55 m (regions.radius_inner_m) stays the sensing bands' [m]
      neighbour_inner_radius_m: 90.0   # a neighbour UAV out to this range whose plan in force fails (≤ R_s + plan_margin_m) is an Ω_i conflict too: a DMPC pair taking opposite sides goes to the reactive layer before 70 m is too late (= inner_radius_m: off) [m]
      warning_time_s: 5.0              # τ_w: a collision predicted within τ_w is a conflict [s], at most 600 (the roll-out is τ_w/T steps)
      conflict_margin_m: 5.0           # predicted separation ≤ R_s + this is a conflict (Ω_o, Ω_m, tracking) [m]
      plan_margin_m: 1.0               # Ω_i, judged on the plan in force: ≤ R_s + this is a conflict (< the DMPC margin) [m]
      path_margin_m: 5.0               # outer flag: a static obstacle within R_s + this of the path ahead [m]
      path_check_length_m: 200.0       # path ahead checked for blocking static obstacles [m], at most 100000
      early_range_m: 200.0             # moving objects beyond R_o up to this range, predicted to conflict, are Ω_o conflicts (≤ R_o: off) [m]
      resolution_deviation_m: 1.0      # a resolution is in force when the flown plan departs from tracking by more than this [m]
      release_margin_m: 0.0            # hysteresis: with a resolution in force, tracking must clear R_s + conflict margin + this [m]
      neighbour_release_margin_m: 5.0  # hysteresis for a neighbour UAV closing on this one, added to release_margin_m [m]

/**/reactive_guard:
  ros__parameters:
    reactive_guard:                    # geometric reactive law, inner layer (choices)
      gain_per_s: 2.0                  # k_ψ: saturates at ω_max unless near tangency (0.76 = ω_max/(π/4) never saturates; measured worse) [1/s]
      head_on_tolerance_rad: 0.1       # |θ| below this is dead ahead: both turn right (0.02 let the two UAVs of a near head-on pair, whose θ differ slightly, turn opposite ways round) [rad]
      lookahead_s: 5.0                 # candidate manoeuvres are scored against every known object this far ahead [s], at most 600
      hold_step_s: 0.5                 # candidates turn at ±ω_max or ±ω_max/2 for multiples of this, then fly straight [s], at most 600
      safe_margin_m: 10.0              # a candidate keeping R_s + this from everything is safe; the law's is kept while safe [m]
