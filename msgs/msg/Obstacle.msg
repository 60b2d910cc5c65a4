# One object in the airspace, as a circle moving at constant velocity.
# Frame: world ENU; positions are the circle centre.

uint8 STATIC=0   # fixed object (e.g. a new building), vx = vy = 0
uint8 DYNAMIC=1  # moving non-cooperative object (bird, balloon, other aircraft)
uint8 UAV=2      # another UAV of the fleet

uint32 id           # object id, unique in the scenario (for kind UAV: its uav_id)
uint8 kind          # STATIC, DYNAMIC or UAV
bool cooperative    # true if its intent is known through communication (/fleet/intent)
float64 x           # [m] centre east position, ENU
float64 y           # [m] centre north position, ENU
float64 vx          # [m/s] velocity east, ENU
float64 vy          # [m/s] velocity north, ENU
float64 radius      # [m] radius of the circle; distance to the object = centre distance - radius
