model: toy
analysis: map
sweep:
  a: {values: [1.0]}
output:
  file: "results/a\nb.h5"
