# hcas parameters (ROS 2 --params-file format). Table 2 of Wang et al., "A Hierarchical
# Collision Avoidance Architecture for Multiple Fixed-Wing UAVs in an Integrated
# Airspace" (IFAC 2020), plus the values the paper leaves open, each marked "choice".
# The single source of parameter defaults: code never invents one.
/**:
  ros__parameters:
    period_s: 0.1                      # T, control and sampling period [s]
    uav:
      speed_m_s: 19.0                  # V, constant cruise speed [m/s]
      max_heading_rate_rad_s: 0.6      # ω_max, |u| bound [rad/s]
    regions:
      radius_safe_m: 30.0              # R_s: d ≤ R_s is a collision [m]
      radius_inner_m: 55.0             # R_i: Ω_i = (R_s, R_i] → reactive_guard [m]
      radius_middle_m: 70.0            # R_m: Ω_m = (R_i, R_m] → dmpc_controller [m]
      radius_outer_m: 80.0             # R_o: Ω_o = (R_m, R_o] → path_planner [m]
      radius_detect_m: 100.0           # R_d ≥ R_o: perceptible radius (choice) [m]

/**/sensing_sim:
  ros__parameters:
    sensing:
      probability_outer: 0.70          # detection probability per cycle in Ω_o (and R_o < d ≤ R_d)
      probability_middle: 0.85         # in Ω_m
      probability_inner: 1.0           # in Ω_i and inside R_s

/**/path_planner:
  ros__parameters:
    plos:                              # pure pursuit + line of sight (Sujit et al. 2014), choice
      lookahead_m: 38.0                # δ = 2V/k₁: zero first-order error on circles [m]
      heading_gain_per_s: 1.0          # k₁ [1/s]
      cross_track_gain_rad_per_m_s: 0.02   # k₂ [rad/(m·s)]
      prediction_horizon_s: 4.0        # roll-out published with cmd/track [s]
