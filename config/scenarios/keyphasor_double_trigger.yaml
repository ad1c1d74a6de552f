name: keyphasor_double_trigger
description: The keyphasor double-triggers for 2 s on a noncontacting seal; the order tracking cannot be trusted (STALE), no contact alarm
preset: set1_no_contact
duration: 8.0
faults:
  - {type: double_trigger, channel: shaft_angle, at: 2.0, duration: 2.0}
expect:
  - {never: WARN}
  - {stale: true, after: fault_start, within_s: 1.0, recover_within_s: 3.0}
  - {final: OK}
