# Small stored map of the beam-thrust constant analysis: N = 2, 3 with and
# without control across both mechanisms (coalescence near 110-116, zero
# crossing near 26-27); also holds the located critical thrusts of finalize.
name: beam_thrust_constant
model: beam-thrust
analysis: constant
parameters:
  sensor_station: 0.2
sweep:
  modes: {values: [2, 3]}
  control_gain: {values: [0.0, 1.0]}
  thrust: {start: 0.0, stop: 130.0, num: 66}
solver: {}
output:
  file: results/beam_thrust_constant.h5
