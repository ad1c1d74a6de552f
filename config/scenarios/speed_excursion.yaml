name: speed_excursion
description: The whole story on one seal (sigma = 0.3 um). Slowing down thins the film (WARN), overspeed loses stability into heavy contact (ERROR), the slow return recovers (WARN, OK)
preset: set1_no_contact
set: {surface_sigma: 3.0e-7}
duration: 26.0
pace: 1.0
timeline:
  - {at: 2.0, name: slow down to 600 rad/s, set: {shaft_speed: 600.0, speed_ramp_rate: 150.0}}
  - {at: 6.0, name: overspeed to 1450 rad/s, set: {shaft_speed: 1450.0, speed_ramp_rate: 150.0}}
  - {at: 13.0, name: back down to 650 rad/s, set: {shaft_speed: 650.0, speed_ramp_rate: 150.0}}
  - {at: 19.5, name: back to 1000 rad/s, set: {shaft_speed: 1000.0, speed_ramp_rate: 150.0}}
expect:
  - {alarm: WARN, after: contact_onset, within_s: 1.5}    # a slow ramp: the film thins from 5 to 4 sigma
  - {alarm: ERROR, after: start, within_s: 13.0}
  - {no_alarm_without_contact: true}
  - {never_ok_in_contact: true, grace_s: 1.5}
  - {max_changes_per_min: 30}
  - {final: OK}
