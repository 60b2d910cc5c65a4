# Broadcast on /fleet/intent: a UAV's newest state and the plan it applies.
# Neighbours use the intents of step k-1 at step k.

std_msgs/Header header  # stamp = sim time of the step
uint32 uav_id           # fleet index of the broadcasting UAV
uint64 step             # simulation step k of state
uint8 layer             # HeadingRateCommand layer value (TRACK, PATH, DMPC, REACTIVE, NONE) that produced the plan
float64 dt              # [s] time between consecutive predicted states (the step period T)
UavState state          # state at step k
State2D[] predicted     # [m, m, rad] predicted states at steps k+1, k+2, ... spaced dt apart
float64[] controls      # [rad/s] planned heading rates for steps k, k+1, ...
