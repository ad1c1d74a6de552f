name: startup_from_rest
description: A sigma = 0.3 um seal at rest on its faces (STALE, the shaft channels cannot tell) started to 1000 rad/s at 250 rad/s^2; contact alarm while the film builds up, then OK
preset: set1_no_contact
set: {surface_sigma: 3.0e-7}
duration: 8.0
timeline:
  - {at: 0.0, name: stopped, set: {shaft_speed: 0.0, speed_ramp_rate: 1.0e+6}}
  - {at: 1.0, name: start up, set: {shaft_speed: 1000.0, speed_ramp_rate: 250.0}}
expect:
  - {no_alarm_without_contact: true}
  - {never_ok_in_contact: true, grace_s: 0.6}
  - {final: OK}
