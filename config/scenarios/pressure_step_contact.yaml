name: pressure_step_contact
description: The sealed pressure of a sigma = 0.3 um seal steps from 5 to 8 bar; the closing force squeezes the film into contact (h_min < 3 sigma, ERROR)
preset: set1_no_contact
set: {surface_sigma: 3.0e-7}
duration: 5.0
timeline:
  - {at: 1.0, name: outer pressure 8 bar, set: {outer_pressure: 8.0e+5}}
expect:
  - {no_alarm_without_contact: true}
  - {alarm: WARN, after: contact_onset, within_revs: 20}
  - {never_ok_in_contact: true, grace_revs: 20}
