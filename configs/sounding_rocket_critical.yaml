# A tapered sounding rocket (8 m; a soft nose cone, a 45 kg payload, 15 kg of
# avionics, a 120 kg engine at the gimbal) under constant thrust with gimbal
# control: the critical thrust in N against the control gain K_theta and the
# sensor station x_G/l.  Converged discretisation by default (the structure's
# own 24 free-free modes plus the end-shear function; docs/models/structure.md).
name: sounding_rocket_critical
model: beam-thrust
analysis: critical
parameters:
  structure:
    length: 8.0
    stations: [0.0, 1.5, 6.5, 8.0]
    bending_stiffness: [3.0e5, 2.5e6, 2.5e6, 1.5e6]
    mass_per_length: [12.0, 35.0, 35.0, 25.0]
    axial_stiffness: [2.0e8, 8.0e8, 8.0e8, 6.0e8]
    point_masses:
      - {station: 0.8, mass: 45.0, rotary_inertia: 1.5}
      - {station: 2.0, mass: 15.0}
      - {station: 8.0, mass: 120.0, rotary_inertia: 6.0}
sweep:
  sensor_station: {values: [0.1, 0.3, 0.5, 0.7, 0.9]}
  control_gain: {start: 0.0, stop: 2.0, num: 9}
solver: {max_thrust: 150.0, thrust_step: 0.5}
output:
  file: results/sounding_rocket_critical.h5
  figure: results/sounding_rocket_critical.png
