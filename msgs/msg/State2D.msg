# Planar pose of a fixed-wing UAV (unicycle model state).
# Frame: the local ENU world frame shared by the whole fleet (x east, y north).

float64 x        # [m] east position, ENU
float64 y        # [m] north position, ENU
float64 heading  # [rad] course angle, from +x (east) counter-clockwise
