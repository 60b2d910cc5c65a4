# Ground-truth state of one UAV at one simulation step (published by sensing_sim on state).

std_msgs/Header header  # stamp = sim time of the step; frame_id = world ENU frame
uint32 uav_id           # fleet index i of the UAV (namespace /uav<i>)
uint64 step             # simulation step k; sim time = k * T
State2D pose            # [m, m, rad] position and heading, ENU
float64 speed           # [m/s] constant airspeed V
float64 heading_rate    # [rad/s] heading rate u applied over the step that ended here, counter-clockwise positive
