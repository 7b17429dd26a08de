# Someone walking up to a vehicle hovering in the living room at (3.5, 2.2), again and again: from (3.5, 5.0)
# to (3.5, 2.5) at 0.8 m/s (they would touch a vehicle that stays put), a short pause, and back.
name: apartment-visitor
description: a person walks up to a vehicle hovering at (3.5, 2.2), pauses, walks back, and repeats
map: apartment
actors:
  - {kind: person, radius: 0.25, height: 1.7, path: [[3.5, 5.0], [3.5, 2.5]], speed_m_s: 0.8, start_s: 0,
     pauses: [{at: 0, s: 3}, {at: 1, s: 2}], loop: true}
