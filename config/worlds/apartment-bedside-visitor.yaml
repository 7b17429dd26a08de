# Someone walking up to the bedside hover spot (8.3, 2.0) from the north, again and again: from (8.3, 4.6) to
# (8.3, 2.3) at 0.8 m/s (they would touch a vehicle that stays put), a short pause, and back.
name: apartment-bedside-visitor
description: a person walks up to a vehicle hovering at the bedside, pauses, walks back, and repeats
map: apartment
actors:
  - {kind: person, radius: 0.25, height: 1.7, path: [[8.3, 4.6], [8.3, 2.3]], speed_m_s: 0.8, start_s: 0,
     pauses: [{at: 0, s: 3}, {at: 1, s: 2}], loop: true}
