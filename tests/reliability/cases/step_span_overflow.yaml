model: toy
analysis: map
sweep:
  a: {start: -1.0e308, stop: 1.0e308, step: 1.0}
