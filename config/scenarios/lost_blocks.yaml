name: lost_blocks
description: 30 % of all blocks are lost for 3 s on a noncontacting seal; no contact alarm
preset: set1_no_contact
pace: 1.0                # a stall or a slow link is a matter of wall time
duration: 8.0
faults:
  - {type: lost_blocks, at: 2.0, duration: 3.0, probability: 0.3}
expect:
  - {never: WARN}
  - {final: OK}
