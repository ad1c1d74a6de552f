# Set 1 over shaft speed x coning at 1 mrad run-out, 21 x 10 = 210 cases: the linear stability
# threshold (docs/sweeps.md) crosses this map.
#   seal-rig sweep config/sweeps/set1_speed_coning.yaml --out runs/set1_coning
#   seal-rig sweep plot runs/set1_coning --x shaft_speed --y coning
base: set1_light_contact
tau_end: 3000
fidelity: live
set: {rotor_runout: 1.0e-3}
axes:
  shaft_speed: {start: 500, stop: 2500, num: 21}
  coning: {start: 0.5e-4, stop: 5.0e-4, num: 10}
