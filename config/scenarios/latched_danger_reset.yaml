name: latched_danger_reset
description: A latched ERROR (overspeed into heavy contact) is refused a reset while the contact lasts and accepted after the seal was brought back
preset: set1_no_contact
set: {surface_sigma: 3.0e-7}
monitor: {latching: true}
duration: 10.0
timeline:
  - {at: 0.5, name: overspeed to 1450 rad/s, set: {shaft_speed: 1450.0, speed_ramp_rate: 300.0}}
  - {at: 4.0, call: alarm_reset}
  - {at: 4.5, name: back to 1000 rad/s, set: {shaft_speed: 1000.0}}
  - {at: 4.6, call: reset}
  - {at: 8.0, call: alarm_reset}
expect:
  - {alarm: ERROR, after: contact_onset, within_revs: 20}
  - {reset: refused, at_call: 1}
  - {reset: accepted, at_call: 2}
  - {final: OK}
