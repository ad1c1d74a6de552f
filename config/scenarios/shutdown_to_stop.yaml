name: shutdown_to_stop
description: A sigma = 0.3 um seal run down from 1000 rad/s to a stop at 250 rad/s^2; the film collapses (contact alarm), at standstill the shaft channels cannot tell (STALE)
preset: set1_no_contact
set: {surface_sigma: 3.0e-7}
duration: 7.0
timeline:
  - {at: 1.0, name: run down to a stop, set: {shaft_speed: 0.0, speed_ramp_rate: 250.0}}
expect:
  - {no_alarm_without_contact: true}
  - {alarm: WARN, after: contact_onset, within_s: 1.0}     # a ramp: the film thins from 5 to 4 sigma
  - {never_ok_in_contact: true, grace_s: 1.0}
  - {final: STALE}
