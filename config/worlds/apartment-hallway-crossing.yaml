# Someone walking back and forth across the living room, between the dock and the bedroom door.
name: apartment-hallway-crossing
description: a person crosses the living room (x = 3.9 m) from the sofa side to the south wall and back
map: apartment
actors:
  - {kind: person, radius: 0.25, height: 1.7, path: [[3.9, 7.6], [3.9, 0.4]], speed_m_s: 1.0, start_s: 8,
     pauses: [{at: 0, s: 3}, {at: 1, s: 3}], loop: true}
