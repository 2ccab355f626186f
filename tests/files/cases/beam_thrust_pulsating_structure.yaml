# configs/sounding_rocket_pulsating.yaml on a few points (SI units of a structure) for the file-format tests.
# The tapered sounding rocket of sounding_rocket_critical.yaml under pulsating
# thrust T(t) = T0 (1 + 0.2 cos 2 pi f t) with gimbal control (K_theta = 1,
# sensor at mid-length): the Floquet chart in N and Hz.  The axial force is the
# forced longitudinal response of the non-uniform bar (EA given; its first
# resonance, ~150 Hz, lies above the chart).  modes: 3 keeps the chart quick
# (< 30 s): the structure's three lowest modes plus the end-shear function, a
# truncation the user chose, not the converged default of 24.
name: beam_thrust_pulsating_structure
model: beam-thrust
analysis: pulsating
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
  modes: 3
  control_gain: 1.0
  sensor_station: 0.5
  thrust_ratio: 0.2
sweep:
  thrust: {start: 1.0e5, stop: 1.1e6, num: 2}
  forcing_frequency: {start: 0.5, stop: 45.0, num: 12}
output:
  file: results/beam_thrust_pulsating_structure.h5
