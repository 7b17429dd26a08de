# A chair with a coat (0.5 x 0.5 x 1.3 m) left in the open part of the living room at (3.2, 5.2): the straight
# way from the dock to the living room's south-east corner (4.8,3.0,1.0) passes within 0.4 m of it (the
# sensing e2e tests use it for the silent-sensor scenario; the ways around it are narrow).
name: apartment-chair-open
description: a chair (0.5 x 0.5 m, 1.3 m with a coat) left in the middle of the living room
map: apartment
obstacles:
  - {shape: box, center: [3.2, 5.2], size: [0.5, 0.5], height: 1.3, yaw_deg: 15}
