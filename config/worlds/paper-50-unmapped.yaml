# Two columns the map does not show on the start-goal line, and a person standing near the goal.
name: paper-50-unmapped
description: two unmapped columns and a box on the way, a person standing near the goal then leaving
map: paper-50
obstacles:
  - {shape: cylinder, center: [4.0, 4.6], radius: 0.3, height: 3.0}
  - {shape: cylinder, center: [6.2, 6.4], radius: 0.25, height: 2.5}
  - {shape: box, center: [5.2, 3.0], size: [0.8, 0.4], height: 1.5, yaw_deg: 30}
actors:
  - {kind: person, radius: 0.25, height: 1.7, path: [[7.6, 7.6], [9.5, 9.5]], speed_m_s: 0.7, start_s: 30}
