# Two UAVs crossing at 135° (nearly head-on): UAV 1 east along y = 0, UAV 2 north-west along y = −x.
# Staged (`start_arc_m`, nodes/core/src/scenario.rs): every UAV starts 400 m before the
# meeting point at the origin, so all arrive there together after about 21 s at 19 m/s.
# Paths are 1,200 m × 300 m rectangles with 60 m corners; on each the straight edge
# through the origin starts 94.25 m along the path (the first corner's arc), so a start
# 400 m before the origin is at arc length 234.25 m.
name: crossing-135
seed: 1
steps: 600                       # 60 s: the meeting and what follows it
sensing: deterministic
arena_m: {x_min: -1000, x_max: 1000, y_min: -1000, y_max: 1000}
placement: {min_separation_m: 100, max_attempts: 100}
uavs:
  - id: 1
    path: {rounded_polygon: {corner_radius_m: 60, vertices_m: [[-600.0, 0.0], [600.0, 0.0], [600.0, 300.0], [-600.0, 300.0]]}}
    start_arc_m: 234.25
  - id: 2
    path: {rounded_polygon: {corner_radius_m: 60, vertices_m: [[424.26, -424.26], [-424.26, 424.26], [-636.40, 212.13], [212.13, -636.40]]}}
    start_arc_m: 234.25
static_obstacles: []
dynamic_obstacles: []
