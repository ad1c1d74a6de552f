# Convergence set, the flat face of set 1 read with the narrow-seal film (Eq. 15 on each line;
# bench/convergence_set.py): a Sobol sample of the operating point and the roughness.
base: set1_flat_face
tau_end: 3000
sample:
  method: sobol
  n: 6
  seed: 27
  bounds:
    shaft_speed: [500, 3000]
    rotor_runout: [5.0e-4, 4.0e-3]
    static_misalignment: [0.0, 8.0e-3]
    surface_sigma: [1.0e-7, 9.0e-7]
