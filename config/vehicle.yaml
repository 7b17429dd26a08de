# The vehicle model: read by the planner (mission/energy.py), the SITL (sitl-sim --vehicle) and the companion
# (vehicle.file in config/companion.yaml). mission/vehicle.py validates every key; docs/vehicle-model.md
# derives the hover power from these numbers and gives their sources.
airframe:
  mass_kg: 0.486                       # take-off mass with the battery
  inertia_kg_m2: [3.8278e-3, 3.8278e-3, 7.1345e-3]   # Ix, Iy, Iz (body FLU)
  arm_length_m: 0.25                   # centre of mass to rotor axis, '+' frame
  translational_drag_n_s_m: [0.032, 0.032, 0.048]    # linear body drag per axis
  rotational_drag_n_m_s: [5.5670e-4, 5.5670e-4, 6.3540e-4]  # aerodynamic friction of the body rates
rotors:
  diameter_m: 0.1524                   # 6 in two-blade props
  thrust_coefficient_n_s2: 1.84e-6     # b: T = b w^2 per rotor (w in rad/s); C_T = 0.11 per rev/s
  figure_of_merit: 0.6                 # ideal induced power / shaft power in hover
  inertia_kg_m2: 8.0e-6                # prop + motor bell about the shaft
  air_density_kg_m3: 1.225             # sea level, 15 C
motors:
  kv_rpm_per_v: 1150                   # 2205-class outrunner
  resistance_ohm: 0.12                 # winding + ESC, per motor
  no_load_current_a: 0.4
  esc_efficiency: 0.95
  max_voltage_v: 17.4                  # rated 2S-4S
  max_current_a: 15                    # ESC current limit per motor (burst)
  idle_throttle: 0.12                  # armed on the ground: rotors turn slowly
battery:
  cells: 3                             # 3S LiPo
  capacity_mah: 1000
  internal_resistance_ohm: 0.04        # whole pack
  voltage_curve:                       # [state of charge, open-circuit cell volts], a typical LiPo discharge
    - [0.0, 3.27]
    - [0.05, 3.61]
    - [0.1, 3.69]
    - [0.2, 3.73]
    - [0.3, 3.77]
    - [0.4, 3.79]
    - [0.5, 3.82]
    - [0.6, 3.87]
    - [0.7, 3.92]
    - [0.8, 3.97]
    - [0.9, 4.08]
    - [1.0, 4.20]
  reserve_pct: 20                      # must remain after a planned mission
avionics:
  power_w: 3.0                         # flight controller, companion computer, camera
