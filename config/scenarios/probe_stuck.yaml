name: probe_stuck
description: Proximity probe 0 sticks for 3 s on a noncontacting seal, film margin from the probes; no contact alarm
preset: set1_no_contact
monitor: {film_source: probes}
duration: 8.0
faults:
  - {type: stuck, channel: probe_0, at: 2.0, duration: 3.0}
expect:
  - {never: WARN}
  - {final: OK}
