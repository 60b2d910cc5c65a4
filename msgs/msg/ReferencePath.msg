# Reference path one UAV follows: the pre-planned closed path, or a replanned one.

std_msgs/Header header  # stamp = sim time at which this revision was planned; frame_id = world ENU frame
uint32 uav_id           # fleet index of the UAV that follows the path
uint32 revision         # increments each time the path changes; 0 = the original path
bool replanned          # true if outer-layer replanning (sub-targets + B-spline) produced it
State2D[] points        # [m, m, rad] samples spaced V*T apart along the path, heading = path tangent
