# Small stored map of the spinning-rocket boundary analysis (Tomita, Example 1
# with representative Magnus terms so that divergence, flutter and whirl all
# appear): 16 x 21 points, located edges, critical curves and overlays.
name: spinning_rocket_boundary
model: spinning-rocket
analysis: boundary
parameters:
  magnus_moment: 0.05
  magnus_force: 0.5
  magnus_mode: 1.0
  inertia_ratio: 0.02
sweep:
  spin: {start: 0.0, stop: 1.5, num: 16}
  speed: {start: 0.0, stop: 4.0, num: 21}
solver: {}
output:
  file: results/spinning_rocket_boundary.h5
