# Someone walking briskly (1.4 m/s) back and forth across the living room at x = 3.9 m, pausing 4 s at each
# end: the planned dock-to-bedside route crosses that line near y = 4.3 m on the way out and back.
name: apartment-crossing-fast
description: a person crosses the dock-to-bedside route at 1.4 m/s, back and forth, pausing at each end
map: apartment
actors:
  - {kind: person, radius: 0.25, height: 1.7, path: [[3.9, 7.0], [3.9, 1.0]], speed_m_s: 1.4, start_s: 0,
     pauses: [{at: 0, s: 4}, {at: 1, s: 4}], loop: true}
