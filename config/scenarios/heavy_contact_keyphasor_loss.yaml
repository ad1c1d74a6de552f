name: heavy_contact_keyphasor_loss
description: The keyphasor is lost during heavy contact (set 2); the monitor keeps the contact alarm or says why it cannot tell (STALE), never OK
preset: set2_heavy_contact
duration: 5.0
faults:
  - {type: keyphasor_loss, channel: shaft_angle, at: 1.5, duration: 2.0}
expect:
  - {alarm: ERROR, after: contact_onset, within_revs: 20}
  - {never_ok_in_contact: true, grace_revs: 20}
  - {final: ERROR}
