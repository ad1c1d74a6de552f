name: no_contact_steady
description: Set 1 with sigma = 0.1 um at 1000 rad/s, a thick film and no contact; the monitor stays OK
preset: set1_no_contact
duration: 8.0
expect:
  - {never: WARN}
  - {no_alarm_without_contact: true}
  - {max_changes_per_min: 8}
  - {final: OK}
