# Two UAVs on the same rounded square flown in opposite directions: they meet head-on
# about every 16 s. The realtime DDS test (nodes/ros_nodes/tests/dds.rs) flies it with one
# UAV's dmpc_controller killed mid-run. Units in the key names: metres, m/s, radians.
name: head_on_pair
seed: 3
steps: 400
sensing: deterministic
arena_m: {x_min: -400, x_max: 400, y_min: -400, y_max: 400}
placement: {min_separation_m: 150, max_attempts: 10000}
uavs:
  - id: 1
    path: {rounded_polygon: {corner_radius_m: 60, vertices_m: [[-150.0, -150.0], [150.0, -150.0], [150.0, 150.0], [-150.0, 150.0]]}}
  - id: 2
    path: {rounded_polygon: {corner_radius_m: 60, vertices_m: [[-150.0, 150.0], [150.0, 150.0], [150.0, -150.0], [-150.0, -150.0]]}}
