name: meter_stuck
description: The face thermocouple sticks for 2 s while the face warms up on a noncontacting seal, then jumps to the true temperature; the meter is not OK, no contact alarm
preset: set1_no_contact
duration: 8.0
faults:
  - {type: stuck, channel: face_temperature, at: 1.0, duration: 2.0}
expect:
  - {never: WARN}
  - {no_alarm_without_contact: true}
  - {final: OK}
