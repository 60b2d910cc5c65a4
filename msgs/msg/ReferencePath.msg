# Reference path one UAV follows: the pre-planned closed path, or a replanned one.

std_msgs/Header header  # stamp = sim time of the step; frame_id = world ENU frame
uint32 uav_id           # fleet index of the UAV that follows the path
uint64 step             # simulation step k: path_planner publishes the path in force every step
uint32 revision         # increments each time the path changes; 0 = the original path
bool replanned          # true if outer-layer replanning (sub-targets + B-spline) produced it
State2D[] points        # [m, m, rad] samples of the closed path, uniformly `spacing` apart in arc length, heading = path tangent
float64 spacing         # [m] arc length between consecutive points (about V*T); lap length = spacing * len(points)
