# Which revision of reference_path is in force at one step (published every step by
# path_planner on reference_revision; reference_path itself is published only when it
# changes, transient-local, so that a late subscriber still gets the path in force).

std_msgs/Header header  # stamp = sim time of the step
uint32 uav_id           # fleet index of the UAV that follows the path
uint64 step             # simulation step k
uint32 revision         # the revision of reference_path in force at step k (0 = the original path)
