name: probe_clipping
description: Proximity probe 2 clips at 4 um (its range) on a noncontacting seal, film margin from the probes; no contact alarm
preset: set1_no_contact
monitor: {film_source: probes}
duration: 6.0
faults:
  - {type: clip, channel: probe_2, at: 2.0, high: 4.0e-6}
expect:
  - {never: WARN}
