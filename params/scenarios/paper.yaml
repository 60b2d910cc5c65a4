# The setting of the paper's Section 4: 5 UAVs on closed, triangle-like curved paths
# of about 1,500 m a lap (1,468 m), each path crossing every other one (2 to 6
# crossings per pair), static obstacles (new buildings) on the paths — five of them
# on crossings of two paths — and dynamic non-cooperative objects (balloons,
# intruders, birds) that keep crossing them. Conflict-rich on purpose, as in the paper.
# Paths: equilateral triangles of circumradius 330 m, corners rounded to 60 m, centred
# 110 m from the origin at 72° steps; UAVs 2 and 4 fly clockwise, the others
# counter-clockwise, so crossings are head-on as well as angled.
# Units are in the key names: metres, metres per second, radians.
# Bounds (nodes/core/src/scenario.rs): steps ≤ 1,000,000; 1 to 10,000 UAVs (100 for `hcas launch`); at most 10,000
# static and 10,000 dynamic obstacles; coordinates and radii within 10,000 km; obstacle
# speeds ≤ 1,000 m/s; heading noise ≤ 100 rad/√s; a path of at most 100,000 samples of V·T.
name: paper
seed: 1
steps: 5000                      # control cycles: 500 s, about 9,500 m per UAV (at most 1,000,000)
sensing: deterministic
arena_m: {x_min: -450, x_max: 450, y_min: -450, y_max: 450}
placement: {min_separation_m: 100, max_attempts: 10000}
uavs:
  - id: 1
    path: {rounded_polygon: {corner_radius_m: 60, vertices_m: [[-220.0, 0.0], [275.0, -285.8], [275.0, 285.8]]}}
  - id: 2
    path: {rounded_polygon: {corner_radius_m: 60, vertices_m: [[-186.8, 350.0], [356.5, 172.8], [-67.7, -209.2]]}}
  - id: 3
    path: {rounded_polygon: {corner_radius_m: 60, vertices_m: [[177.6, -128.9], [-54.4, 392.6], [-389.6, -69.9]]}}
  - id: 4
    path: {rounded_polygon: {corner_radius_m: 60, vertices_m: [[-54.4, -392.6], [-389.6, 69.9], [177.6, 128.9]]}}
  - id: 5
    path: {rounded_polygon: {corner_radius_m: 60, vertices_m: [[-67.7, 209.2], [-186.8, -350.0], [356.5, -172.8]]}}
static_obstacles:                # buildings; the comment names the paths they sit on
  - {id: 101, center_m: [164.0, 0.0], radius_m: 15}      # crossing of paths 2 and 5
  - {id: 102, center_m: [51.0, 156.0], radius_m: 12}     # crossing of paths 1 and 3
  - {id: 103, center_m: [-281.0, -81.0], radius_m: 15}   # crossing of paths 3 and 4
  - {id: 104, center_m: [-10.0, -292.0], radius_m: 12}   # crossing of paths 4 and 5
  - {id: 105, center_m: [-164.0, 242.0], radius_m: 15}   # crossing of paths 2 and 3
  - {id: 106, center_m: [275.0, -20.0], radius_m: 10}    # on path 1
dynamic_obstacles:
  - {id: 201, radius_m: 8, motion: {constant_velocity: {position_m: [-400, 300], velocity_m_s: [6.0, -4.0]}}}    # balloon
  - {id: 202, radius_m: 5, motion: {constant_velocity: {position_m: [400, 0], velocity_m_s: [-10.0, 2.0]}}}     # intruder
  - {id: 203, radius_m: 5, motion: {constant_velocity: {position_m: [0, -440], velocity_m_s: [1.5, 9.0]}}}      # intruder
  - {id: 204, radius_m: 2, motion: {random_walk: {position_m: [0, 0], speed_m_s: 8, heading_rad: 0.7, heading_noise_rad_per_sqrt_s: 0.5}}}       # bird
  - {id: 205, radius_m: 2, motion: {random_walk: {position_m: [-200, -200], speed_m_s: 9, heading_rad: 2.0, heading_noise_rad_per_sqrt_s: 0.5}}}  # bird
