name: flat_face_failure
description: Set 1 with a flat face (Fig. 8), severe contact; ERROR within 20 revolutions of the onset
preset: set1_flat_face
duration: 4.0
expect:
  - {alarm: ERROR, after: contact_onset, within_revs: 20}
  - {never_ok_in_contact: true, grace_revs: 20}
  - {final: ERROR}
