# Convergence set, parameter set 1 (bench/convergence_set.py): a Sobol sample of the operating
# point, the coning and the roughness about set 1's seal. Also a valid `seal-rig sweep` spec.
base: set1_light_contact
tau_end: 3000
sample:
  method: sobol
  n: 16
  seed: 25
  bounds:
    coning: [5.0e-5, 1.0e-3]
    shaft_speed: [500, 3000]
    rotor_runout: [5.0e-4, 4.0e-3]
    static_misalignment: [0.0, 8.0e-3]
    surface_sigma: [1.0e-7, 9.0e-7]
