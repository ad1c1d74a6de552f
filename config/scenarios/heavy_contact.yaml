name: heavy_contact
description: Set 2 at the operating point of Fig. 7, heavy aperiodic contact; ERROR within 20 revolutions
preset: set2_heavy_contact
duration: 4.0
expect:
  - {alarm: ERROR, after: contact_onset, within_revs: 20}
  - {never_ok_in_contact: true, grace_revs: 20}
  - {final: ERROR}
