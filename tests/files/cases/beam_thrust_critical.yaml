# Small critical-thrust sweep (both mechanisms: coalescence without control,
# frequency through zero with K_theta = 1) for the file-format tests.
name: beam_thrust_critical
model: beam-thrust
analysis: critical
parameters:
  sensor_station: 0.5
sweep:
  control_gain: {values: [0.0, 1.0]}
  modes: {values: [2, 3]}
solver:
  max_thrust: 150.0
  thrust_step: 1.0
output:
  file: results/beam_thrust_critical.h5
