model: wing-rock
analysis: amplitude
sweep:
  alpha0_deg: {values: [25, 30]}
solver:
  simulate: false
  continuation: {enabled: false}
  onset_search_deg: [-1.0e308, 1.0e308]
