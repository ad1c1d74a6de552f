name: meter_drift
description: The friction torque meter's zero drifts by 2.5 mN m/s (1 % of its reading a second) for 4 s on a noncontacting seal; the torque's baseline follows it, no contact alarm
preset: set1_no_contact
duration: 8.0
faults:
  - {type: drift, channel: friction_torque, at: 2.0, duration: 4.0, rate: 2.5e-3}
expect:
  - {never: WARN}
  - {no_alarm_without_contact: true}
  - {final: OK}
