# Someone standing in the bedroom door (x = 6 m, y 1.55-2.45 m) until t = 55 s, then walking out of the
# way to the bedroom's far side (the dock-to-bedside route reaches the door around t = 40-50 s).
name: apartment-doorway-brief
description: a person stands in the only door to the bedroom until t = 55 s, then steps aside into the bedroom
map: apartment
actors:
  - {kind: person, radius: 0.25, height: 1.7, path: [[6.0, 2.0], [7.0, 4.3]], speed_m_s: 0.8, start_s: 55}
