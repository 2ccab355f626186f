# Small Fig. 8 chart (omega_L = 4) for the regression suite: grid values,
# located edges, loci and widths of the pulsating analysis.
name: beam_thrust_pulsating
model: beam-thrust
analysis: pulsating
parameters:
  modes: 2
  control_gain: 1.0
  sensor_station: 0.5
  thrust_ratio: 0.1
  longitudinal_frequency: 4.0
sweep:
  thrust: {start: 4.0, stop: 22.0, num: 4}
  forcing_frequency: {start: 1.0, stop: 6.0, num: 30}
solver:
  method: floquet
  search_iterations: 15
  # edges far below the default 1e-8, so that round-off-level changes of the
  # numerics cannot move them by more than the comparison tolerance (1e-9)
  edge_tolerance: 1.0e-11
output:
  file: results/beam_thrust_pulsating.h5
