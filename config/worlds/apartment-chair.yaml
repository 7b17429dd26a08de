# A chair left on the planned route (dock to kitchen crosses x = 4.7 m at y = 3.27 m), a coat over its
# back (1.3 m: the sensor sees only its horizontal plane at the vehicle's height, about 1.1 m here).
name: apartment-chair
description: a chair (0.5 x 0.5 m, 1.3 m with a coat) left on the way from the dock to the bedroom door
map: apartment
obstacles:
  - {shape: box, center: [4.7, 3.25], size: [0.5, 0.5], height: 1.3, yaw_deg: 15}
