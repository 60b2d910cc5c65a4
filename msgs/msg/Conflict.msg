# One object inside a detection region of a UAV.

uint8 OUTER=1   # R_m < d <= R_o: resolved by path_planner (priority 3)
uint8 MIDDLE=2  # R_i < d <= R_m: resolved by dmpc_controller (priority 2)
uint8 INNER=3   # R_s < d <= R_i: resolved by reactive_guard (priority 1, highest)
uint8 COLLISION=4  # d <= R_s: inside the safety radius (handled as INNER)

uint32 object_id                # Obstacle id of the object
uint8 kind                      # Obstacle kind of the object (Obstacle.STATIC, DYNAMIC, UAV)
uint8 region                    # OUTER, MIDDLE, INNER or COLLISION: the region the object is in now
float64 distance                # [m] current distance d (centre distance minus obstacle radius)
float64 predicted_min_distance  # [m] minimum distance over the prediction horizon
float64 time_to_min             # [s] time from now until that minimum distance
bool blocks_path                # true if a static obstacle blocks the reference path (an outer-layer conflict)
