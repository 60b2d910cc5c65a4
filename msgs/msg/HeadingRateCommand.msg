# Heading-rate command proposed by one layer (cmd/track, cmd/dmpc, cmd/reactive)
# or chosen by the arbiter (cmd).

uint8 TRACK=0     # normal tracking of the reference path (PLOS guidance)
uint8 PATH=1      # outer layer: path replanning
uint8 DMPC=2      # middle layer: distributed MPC
uint8 REACTIVE=3  # inner layer: geometric reactive law
uint8 NONE=4      # no layer (nothing applied)

std_msgs/Header header  # stamp = sim time of the step the command is for
uint32 uav_id           # fleet index of the commanded UAV
uint64 step             # simulation step k the command applies to
uint8 layer             # TRACK, PATH, DMPC, REACTIVE or NONE: who produced it
float64 heading_rate    # [rad/s] commanded heading rate u, counter-clockwise positive, |u| <= omega_max
bool valid              # false if the layer has nothing to propose this step (heading_rate is then unused)
State2D[] predicted     # [m, m, rad] predicted states at steps k+1, k+2, ... (may be empty)
float64[] controls      # [rad/s] the plan's heading rates: controls[j] flies step k+j to k+j+1 (may be empty)
float64 solve_time      # [s] wall-clock time the layer spent computing the command
