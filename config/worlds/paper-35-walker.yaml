# A person walking diagonally across the seed scenario, and a cat wandering near the goal.
name: paper-35-walker
description: a person walks between (2, 8) and (8, 2) across the start-goal line; a pet near the goal
map: paper-35
actors:
  - {kind: person, radius: 0.25, height: 1.75, path: [[2.0, 8.0], [8.0, 2.0]], speed_m_s: 0.9, start_s: 5,
     loop: true}
  - {kind: pet, radius: 0.2, height: 0.4, path: [[7.0, 8.8], [8.0, 7.0], [9.2, 8.0]], speed_m_s: 0.5,
     pauses: [{at: 1, s: 6}], loop: true}
