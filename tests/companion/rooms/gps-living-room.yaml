# A living room with room for a GPS-grade estimate (sitl-sim --realism px4-sih): PX4 SIH's estimate, on
# its simulated GPS, wanders 0.2 m per axis, so the true vehicle moves up to about 0.6 m from where the
# companion believes it is. Everything the drone hovers near (the dock, the armchair place) is at least
# 0.9 m from a surface (0.65 m beyond the vehicle's 0.25 m radius). In the shipped apartment the dock is
# 0.5 m from the north wall: an estimate that wanders like this one puts the true vehicle into that wall
# whatever the companion does (docs/px4-sih.md, "A GPS-grade estimate indoors").
name: gps-living-room
description: 'Living room, 8 x 6 x 2.6 m, furniture at least 0.9 m from where the drone hovers'
room:
  size: [8.0, 6.0, 2.6]
start: [1.2, 3.0, 1.0]
places:
  dock: [1.2, 3.0, 1.0]
  armchair: [5.3, 3.0, 1.0]
obstacles:
  - {name: sofa, shape: box, center: [3.3, 5.3], size: [2.0, 0.8], height: 0.8, no_overfly: true}
  - {name: coffee table, shape: box, center: [3.3, 0.9], size: [1.0, 0.6], height: 0.45}
  - {name: bookshelf, shape: box, center: [0.3, 0.7], size: [0.6, 1.2], height: 2.0}
  - {name: floor lamp, shape: cylinder, center: [7.4, 5.4], radius: 0.2, height: 1.6}
  - {name: armchair, shape: box, center: [6.6, 3.0], size: [0.8, 0.8], height: 0.9, no_overfly: true}
