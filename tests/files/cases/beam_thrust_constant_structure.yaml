# configs/sounding_rocket_frequencies.yaml on a few points (SI units of a structure) for the file-format tests.
# The tapered sounding rocket of sounding_rocket_critical.yaml with gimbal
# control (K_theta = 1, sensor at mid-length): its elastic frequencies in Hz
# against the thrust in N, up to the divergence (zero-crossing) thrust, which
# is independent of the gain and the sensor station (docs/models/structure.md).
name: beam_thrust_constant_structure
model: beam-thrust
analysis: constant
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
  control_gain: 1.0
  sensor_station: 0.5
sweep:
  thrust: {start: 0.0, stop: 1.4e6, num: 8}
output:
  file: results/beam_thrust_constant_structure.h5
