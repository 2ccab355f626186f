# Small wing-rock amplitude map (from the regression case, with continuation): below onset, above onset
# and a divergent point (uniform beta-dot reading, paper IC).
name: wing_rock_amplitude
model: wing-rock
analysis: amplitude
parameters:
  aero: appendix-b-uniform
sweep:
  alpha0_deg: {values: [24.0, 30.0, 38.0]}
solver:
  simulate: true
  simulation: {max_duration: 100.0, segment: 10.0, rtol: 1.0e-8}
  continuation: {}  # the branch tables are part of the file
output:
  file: results/wing_rock_amplitude.h5
