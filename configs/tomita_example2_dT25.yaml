# Tomita (1964) Example 2 (Figs. 7-8), tail arm d_T = -0.25: the printed
# CL_N = 2, CL_T = 8, mu = 1e-3, 1/k^2 = 10, C.G. at mid-length, d_N = 0.4.
# ASSUMPTION (documented in docs/models/spinning_rocket.md): Fig. 3's mode
# data are not in the text, so f and f' at the stations are those of the
# first free-free mode of a UNIFORM body (closed form, int f^2 dxi = 1,
# f' = -d phi/d xi on Tomita's forward axis) at xi = 0.1 (nose) and
# xi = 0.5 - d_T (tail).  One case per d_T: the arm is a station property,
# not a sweepable parameter.  tests/validation/test_tomita_paper.py checks
# the station values against the closed-form mode.
name: tomita_example2_dT25
model: spinning-rocket
analysis: boundary
parameters:
  mu: 1.0e-3
  gyration_sq: 0.1
  stations:
    - {name: nose, CL: 2.0, arm: 0.4, mode: 1.0743286726189896, mode_slope: 9.147072500662913}
    - {name: tail, CL: 8.0, arm: -0.25, mode: -0.19839085829474035, mode_slope: -7.43950417205756}
sweep:
  spin: {start: 0.0, stop: 1.5, num: 76}
  speed: {start: 0.0, stop: 6.0, num: 151}
solver: {}
output:
  file: results/tomita_example2_dT25.h5
  figure: results/tomita_example2_dT25.png
