name: speed_ramp_contact_onset
description: A sigma = 0.3 um set 1 seal ramped from 1000 to 1450 rad/s loses stability near 1350 rad/s into heavy contact; ERROR within 20 revolutions, nothing before
preset: set1_no_contact
set: {surface_sigma: 3.0e-7}
duration: 8.0
timeline:
  - {at: 1.0, name: ramp to 1450 rad/s, set: {shaft_speed: 1450.0, speed_ramp_rate: 100.0}}
expect:
  - {no_alarm_without_contact: true}
  - {alarm: ERROR, after: contact_onset, within_revs: 20}
  - {never_ok_in_contact: true, grace_revs: 20}
  - {final: ERROR}
