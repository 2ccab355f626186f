model: toy
analysis: map
sweep:
  a: {start: 0, stop: 1.0e300, step: 1.0e-300}
