name: heavy_contact_stall
description: The stream stalls for 2 s during heavy contact (set 2); STALE while it stalls, the contact alarm again after, never OK
preset: set2_heavy_contact
pace: 1.0                # a stall or a slow link is a matter of wall time
duration: 5.0
faults:
  - {type: stall, at: 1.5, duration: 2.0}
expect:
  - {alarm: ERROR, after: contact_onset, within_revs: 20}
  - {stale: true, after: fault_start, within_s: 2.0}
  - {never_ok_in_contact: true, grace_revs: 20}
  - {final: ERROR}
