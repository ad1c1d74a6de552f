name: keyphasor_loss
description: The keyphasor is lost for 2 s on a noncontacting seal; STALE within 1 s, OK within 3 s of its return, no contact alarm
preset: set1_no_contact
duration: 8.0
faults:
  - {type: keyphasor_loss, channel: shaft_angle, at: 2.0, duration: 2.0}
expect:
  - {never: WARN}
  - {stale: true, after: fault_start, within_s: 1.0, recover_within_s: 3.0}
  - {final: OK}
