name: tilt_noise_burst
description: A noise burst (20 urad) on the tilt channel gamma_xi for 2 s on a noncontacting seal; no contact alarm
preset: set1_no_contact
duration: 7.0
faults:
  - {type: noise, channel: gamma_xi, at: 2.0, duration: 2.0, std: 2.0e-5}
expect:
  - {never: WARN}
  - {final: OK}
