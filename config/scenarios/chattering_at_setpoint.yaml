name: chattering_at_setpoint
description: A sigma = 0.3 um seal at 750 rad/s hovers at the 4 sigma alert line; the deadband and the off-delay keep the alarm from chattering
preset: set1_no_contact
set: {surface_sigma: 3.0e-7, shaft_speed: 750.0}
duration: 15.0
expect:
  - {max_changes_per_min: 8}
  - {never: ERROR}
  - {no_alarm_without_contact: true}
