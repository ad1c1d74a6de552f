name: heavy_contact_flat_out
description: Set 2 heavy contact streamed flat out (pace 0, as fast as the simulator computes); the monitor keeps up, ERROR within 20 revolutions, never STALE
preset: set2_heavy_contact
pace: 0.0                # as fast as the simulator computes: the monitor must keep up
duration: 6.0
expect:
  - {alarm: ERROR, after: contact_onset, within_revs: 20}
  - {never: STALE}
  - {never_ok_in_contact: true, grace_revs: 20}
  - {final: ERROR}
