model: toy
analysis: map
sweep:
  a: {values: [1.0, .nan, 3.0]}
