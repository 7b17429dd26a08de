# Someone standing in the bedroom door (x = 6 m, y 1.55-2.45 m) for the first 40 s, then walking away.
name: apartment-doorway
description: a person blocks the only door to the bedroom and kitchen, then walks into the bedroom
map: apartment
actors:
  - {kind: person, radius: 0.25, height: 1.7, path: [[6.0, 2.0], [7.5, 3.2]], speed_m_s: 0.8, start_s: 40}
