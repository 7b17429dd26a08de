# Someone standing in the bedroom door (x = 6 m, y 1.55-2.45 m) the whole time: the bedroom cannot be reached.
name: apartment-doorway-stays
description: a person stands in the only door to the bedroom and does not move
map: apartment
actors:
  - {kind: person, radius: 0.25, height: 1.7, path: [[6.0, 2.0]]}
