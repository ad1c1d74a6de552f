name: heavy_contact_probe_dropout
description: A probe drops out during heavy contact (set 2), film margin from the probes; the contact alarm stays (the contact force still tells)
preset: set2_heavy_contact
monitor: {film_source: probes}
duration: 5.0
faults:
  - {type: dropout, channel: probe_0, at: 1.5, duration: 2.0}
expect:
  - {alarm: ERROR, after: contact_onset, within_revs: 20}
  - {never_ok_in_contact: true, grace_revs: 20}
