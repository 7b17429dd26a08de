# Companion daemon configuration (companion/config.py validates every key; unknown keys are errors).
link:
  connect: udpin:127.0.0.1:14540      # PX4 SITL API link; serial: /dev/ttyACM0:57600; ArduPilot SITL: tcp:127.0.0.1:5760
  dialect: auto                       # px4 | ardupilot | auto (from the HEARTBEAT autopilot id)
  signing_key: null                   # file with 64 hex characters (MAVLink 2 signing)
  system_id: 1
  component_id: 191                   # MAV_COMP_ID_ONBOARD_COMPUTER
  connect_timeout_s: 30
  heartbeat_timeout_s: 3.0
frame:
  origin: null                        # [x, y, z]: pin the FC's local origin in the room (default: align at the dock)
  yaw_deg: 0
mission:
  map: config/rooms/apartment.yaml    # for `companion run`
  hover_s: 3.0
  arrival_radius_m: 0.3
  armable_deadline_s: 60              # real ArduPilot needs about 45 s after boot
  arm_deadline_s: 20
  takeoff_deadline_s: 30
  land_deadline_s: 60
  settle_deadline_s: 10
  takeoff_speed_m_s: 0.5
  land_speed_m_s: 0.4
setpoints:
  rate_hz: 20                         # 2..100; 50 for aggressive tracking
  yaw: fixed                          # fixed | path (nose along the horizontal velocity)
  yaw_deg: null                       # fixed yaw (room frame, CCW from east); null = heading at takeoff
  pre_stream_s: 1.0                   # stream this long before the OFFBOARD switch
  realtime_priority: 10               # SCHED_FIFO for the streamer thread when permitted (CAP_SYS_NICE); 0 = off
  gil_switch_interval_ms: 0.2         # 0.1..10: the interpreter lock changes hands at least this often
planner:
  algorithm: wca-hs
  population: 50
  iterations: 1000
  hs_iterations: 100
  waypoints: null                     # K (default of the planner: 5)
  seed: 0
  replan_iterations: 200              # in-flight replanning budget (must finish within ~1 s)
  replan_hs_iterations: 50
safety:
  profile: normal                     # normal | low-light (larger margin, lower speed)
  tracking_error_max_m: 1.0
  lookahead_s: 1.0                    # predicted-breach horizon
  breach_tolerance_m: 0.08            # a prediction may dip this far into the buffer before we act
  telemetry_timeout_s: 1.0
  battery_land_pct: 10                # in flight: land now below this
  battery_min_v: null
  battery_low_hold_s: 2.0             # below battery_min_v this long (s) before it lands
  max_replans: 3
vehicle:
  file: null                          # vehicle model (mass, rotors, motors, battery, reserve); null: config/vehicle.yaml
control:
  socket: null                        # default: $RUNTIME_DIRECTORY/control.sock or /tmp/companion-<uid>/control.sock
logs:
  dir: logs
web:                                  # the household's page (docs/web.md), served by `companion run`
  listen: 127.0.0.1:8080              # HOST:PORT; a LAN address (e.g. 192.168.1.20:8080) only when written here; null = off
  token_file: null                    # default: $STATE_DIRECTORY/web-token or ~/.local/state/companion/web-token
mqtt:                                 # Home Assistant over MQTT discovery (docs/home-assistant.md)
  host: null                          # broker host name or address; null = off
  port: 1883
  username: null
  password_file: null                 # file whose first line is the password (mode 0600)
  tls: false                          # TLS to the broker (system CA store, or ca_file)
  ca_file: null
  discovery_prefix: homeassistant
  base_topic: assistant_drone
