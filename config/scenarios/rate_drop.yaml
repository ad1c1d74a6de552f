name: rate_drop
description: The publication rate halves for 3 s on a noncontacting seal (a slow link); no contact alarm
preset: set1_no_contact
pace: 1.0                # a stall or a slow link is a matter of wall time
duration: 8.0
faults:
  - {type: rate_drop, at: 2.0, duration: 3.0, factor: 0.5}
expect:
  - {never: WARN}
  - {final: OK}
