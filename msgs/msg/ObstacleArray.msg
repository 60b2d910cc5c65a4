# Objects seen by one UAV at one step (detections), or every object exactly (/world/truth).

std_msgs/Header header  # stamp = sim time of the step; frame_id = world ENU frame
uint32 uav_id           # observing UAV; unused (0) on /world/truth
uint64 step             # simulation step k
Obstacle[] obstacles    # the objects, in no particular order
