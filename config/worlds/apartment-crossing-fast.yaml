# Someone walking briskly (1.4 m/s) back and forth across the living room at x = 3.9 m, pausing 4 s at each
# end: a route from the dock to the living room's south-east corner (e.g. 4.8,3.0,1.0) crosses that line.
name: apartment-crossing-fast
description: a person crosses the living room at 1.4 m/s, back and forth, pausing 4 s at each end
map: apartment
actors:
  - {kind: person, radius: 0.25, height: 1.7, path: [[3.9, 7.0], [3.9, 1.0]], speed_m_s: 1.4, start_s: 0,
     pauses: [{at: 0, s: 4}, {at: 1, s: 4}], loop: true}
