name: meter_dropout
description: The friction torque meter drops out (reads 0 N m, a broken loop) for 3 s on a noncontacting seal; the meter is not OK, no contact alarm
preset: set1_no_contact
duration: 8.0
faults:
  - {type: dropout, channel: friction_torque, at: 2.0, duration: 3.0, value: 0.0}
expect:
  - {never: WARN}
  - {no_alarm_without_contact: true}
  - {final: OK}
