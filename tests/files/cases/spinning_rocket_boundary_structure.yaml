# configs/sounding_rocket_pu_map.yaml on a few points (SI units of a structure) for the file-format tests.
# A slender spinning sounding rocket (6 m, stiffer mid-body, a 20 kg payload and
# a 40 kg motor case near the tail): Tomita's P-U stability map computed from
# the structure itself -- first free-free bending mode (omega_B, f, f'), C.G.,
# radius of gyration -- and two lifting stations (nose, fins) at sea-level
# density.  Speed in m/s, spin in rad/s (nondimensional axes written too).
name: spinning_rocket_boundary_structure
model: spinning-rocket
analysis: boundary
parameters:
  structure:
    length: 6.0
    stations: [0.0, 1.0, 5.0, 6.0]
    bending_stiffness: [2.0e4, 6.0e4, 6.0e4, 4.0e4]
    mass_per_length: [15.0, 30.0, 30.0, 25.0]
    point_masses:
      - {station: 5.8, mass: 40.0, rotary_inertia: 2.0}
      - {station: 0.8, mass: 20.0}
  aerodynamics:
    air_density: 1.225
    reference_area: 0.08
    stations:
      - {name: nose, position: 0.6, CL: 2.0}
      - {name: fins, position: 5.7, CL: 8.0}
sweep:
  spin: {start: 0.0, stop: 40.0, num: 5}
  speed: {start: 0.0, stop: 800.0, num: 9}
output:
  file: results/spinning_rocket_boundary_structure.h5
