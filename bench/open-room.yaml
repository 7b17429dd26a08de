name: open-room
description: 'An empty 8 x 6 x 2.6 m room for bench/autopilot_response.py: the bench flies 1 m up and 3 m
  east from the dock, and a drifting estimate (sitl-sim --realism) must not put the true vehicle into
  furniture while it does'
room:
  size: [8.0, 6.0, 2.6]
start: [2.0, 3.0, 1.0]
places:
  dock: [2.0, 3.0, 1.0]
