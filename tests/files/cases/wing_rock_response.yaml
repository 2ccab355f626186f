# Short roll-pitch response (paper Fig. 6 setting, 10 s) for the file-format tests.
name: wing_rock_response
model: wing-rock
analysis: response
parameters:
  aero: appendix-b-uniform
sweep:
  alpha0_deg: {values: [31.0]}
solver:
  duration: 10.0
  samples: 201
output:
  file: results/wing_rock_response.h5
