# A chair left in the living room, with a coat over its back (1.3 m: the sensor sees only its horizontal
# plane at the vehicle's height, so an obstacle must reach that height to be seen).
name: apartment-chair
description: a chair (0.5 x 0.5 m, 1.3 m with a coat) left on the way from the dock to the bedroom door
map: apartment
obstacles:
  - {shape: box, center: [4.6, 3.0], size: [0.5, 0.5], height: 1.3, yaw_deg: 15}
