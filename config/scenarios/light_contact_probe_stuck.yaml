name: light_contact_probe_stuck
description: A probe sticks during light contact (set 1, Fig. 5), film margin from the probes; the contact alarm stays
preset: set1_light_contact
monitor: {film_source: probes}
duration: 6.0
faults:
  - {type: stuck, channel: probe_1, at: 1.5, duration: 3.0}
expect:
  - {alarm: WARN, after: contact_onset, within_revs: 20}
  - {never_ok_in_contact: true, grace_revs: 20}
