# Set 1 with a flat face (coning 0) and its own balance radius: Fig. 8, instability into severe contact.
# All values SI. Every parameter is documented in docs/parameters.md.
simulator:
  ros__parameters:
    # operating conditions
    shaft_speed: 1000.0          # rad/s
    rotor_runout: 2.0e-3         # rad
    static_misalignment: 5.0e-3  # rad
    inner_pressure: 1.0e5        # Pa (absolute)
    outer_pressure: 5.0e5        # Pa (absolute)
    viscosity: 0.5e-3            # Pa s
    # seal (Table 2)
    stator_mass: 1.5             # kg
    radius_of_gyration: 0.04     # m
    axial_stiffness: 1.0e5       # N/m, K_sz
    axial_damping: 300.0         # N s/m, D_sz
    spring_force: 20.0           # N
    # surface (Table 1)
    plasticity_index: 5.0
    elastic_modulus: 24.0e9      # Pa
    poisson_ratio: 0.3
    asperity_density: 4.2e11     # 1/m^2
    asperity_radius: 1.7e-6      # m
    # run and numerics
    sample_rate: 20480.0         # Hz
    tau_end: 3000.0              # rad (tau = n t)
    fidelity: live               # live | reference | custom

# The seal's roughness, clearance and dam: read by every node of the rig (the monitor needs
# them as much as the simulator does), so one preset configures both for the same seal. Last in
# the file: ROS applies a file's sections in the order they first appear and puts a command-line
# override (-p NAME:=VALUE) in '/**', so with '/**' last such an override still wins.
/**:
  ros__parameters:
    clearance: 5.0e-6            # m, C0
    surface_sigma: 7.0e-7        # m
    inner_radius: 0.03           # m
    outer_radius: 0.04           # m
    coning: 0.0                  # rad, beta (flat face)
