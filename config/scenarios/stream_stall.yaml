name: stream_stall
description: The stream stalls for 2 s on a noncontacting seal; STALE within 2 s, OK within 3 s of the data's return
preset: set1_no_contact
pace: 1.0                # a stall or a slow link is a matter of wall time
duration: 8.0
faults:
  - {type: stall, at: 2.0, duration: 2.0}
expect:
  - {never: WARN}
  - {stale: true, after: fault_start, within_s: 2.0, recover_within_s: 3.0}
  - {final: OK}
