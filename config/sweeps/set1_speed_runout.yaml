# The map of docs/sweeps.md: set 1 (Fig. 5) over shaft speed x rotor run-out, 21 x 15 = 315 cases.
#   seal-rig sweep config/sweeps/set1_speed_runout.yaml --out runs/set1_map
#   seal-rig sweep plot runs/set1_map --x shaft_speed --y rotor_runout
base: set1_light_contact
tau_end: 3000          # rad; statistics over the second half (1500 rad, about 240 revolutions)
fidelity: live
set: {surface_sigma: 7.0e-7}
axes:
  shaft_speed: {start: 500, stop: 2500, num: 21}
  rotor_runout: {start: 0.5e-3, stop: 4.0e-3, num: 15}
