# Six UAVs swapping through a centre: courses every 60°, all through the origin.
# Staged (`start_arc_m`, nodes/core/src/scenario.rs): every UAV starts 400 m before the
# meeting point at the origin, so all arrive there together after about 21 s at 19 m/s.
# Paths are 1,200 m × 300 m rectangles with 60 m corners, each on the left of its UAV's
# line through the origin; on each the straight edge through the origin starts 94.25 m
# along the path (the first corner's arc), so a start 400 m before the origin is at arc
# length 234.25 m.
name: swap-6
seed: 1
steps: 600                       # 60 s: the meeting and what follows it
sensing: deterministic
arena_m: {x_min: -1000, x_max: 1000, y_min: -1000, y_max: 1000}
placement: {min_separation_m: 100, max_attempts: 100}
uavs:
  - id: 1
    path: {rounded_polygon: {corner_radius_m: 60, vertices_m: [[-600.00, 0.00], [600.00, 0.00], [600.00, 300.00], [-600.00, 300.00]]}}
    start_arc_m: 234.25
  - id: 2
    path: {rounded_polygon: {corner_radius_m: 60, vertices_m: [[-300.00, -519.62], [300.00, 519.62], [40.19, 669.62], [-559.81, -369.62]]}}
    start_arc_m: 234.25
  - id: 3
    path: {rounded_polygon: {corner_radius_m: 60, vertices_m: [[300.00, -519.62], [-300.00, 519.62], [-559.81, 369.62], [40.19, -669.62]]}}
    start_arc_m: 234.25
  - id: 4
    path: {rounded_polygon: {corner_radius_m: 60, vertices_m: [[600.00, 0.00], [-600.00, 0.00], [-600.00, -300.00], [600.00, -300.00]]}}
    start_arc_m: 234.25
  - id: 5
    path: {rounded_polygon: {corner_radius_m: 60, vertices_m: [[300.00, 519.62], [-300.00, -519.62], [-40.19, -669.62], [559.81, 369.62]]}}
    start_arc_m: 234.25
  - id: 6
    path: {rounded_polygon: {corner_radius_m: 60, vertices_m: [[-300.00, 519.62], [300.00, -519.62], [559.81, -369.62], [-40.19, 669.62]]}}
    start_arc_m: 234.25
static_obstacles: []
dynamic_obstacles: []
