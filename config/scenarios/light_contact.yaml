name: light_contact
description: Set 1 at the operating point of Fig. 5, light contact at the inner radius from the start; WARN, not ERROR
preset: set1_light_contact
duration: 5.0
expect:
  - {alarm: WARN, after: contact_onset, within_revs: 20}
  - {never: ERROR}
  - {never_ok_in_contact: true, grace_revs: 20}
  - {max_changes_per_min: 12}
