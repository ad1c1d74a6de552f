name: late_blocks
description: Blocks arrive up to 0.2 s late (jitter) for 3 s on a noncontacting seal; no contact alarm
preset: set1_no_contact
pace: 1.0                # a stall or a slow link is a matter of wall time
duration: 8.0
faults:
  - {type: late_blocks, at: 2.0, duration: 3.0, max_delay_s: 0.2}
expect:
  - {never: WARN}
  - {final: OK}
