# A chair with a coat (0.5 x 0.5 x 1.3 m) left in the open part of the living room at (3.9, 4.6): the straight
# way from the dock to the living room's south-east corner (4.8,3.0,1.0) passes within 0.6 m of it; the way
# around goes north and east of it.
name: apartment-chair-open
description: a chair (0.5 x 0.5 m, 1.3 m with a coat) left in the middle of the living room
map: apartment
obstacles:
  - {shape: box, center: [3.9, 4.6], size: [0.5, 0.5], height: 1.3, yaw_deg: 15}
