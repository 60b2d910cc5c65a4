# Conflicts of one UAV at one step (published by conflict_detector on conflicts).

std_msgs/Header header  # stamp = sim time of the step
uint32 uav_id           # fleet index of the UAV
uint64 step             # simulation step k
bool outer              # true if at least one conflict is in the outer region
bool middle             # true if at least one conflict is in the middle region
bool inner              # true if at least one conflict is in the inner region
Conflict[] conflicts    # one entry per object inside a detection region
