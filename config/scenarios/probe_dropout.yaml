name: probe_dropout
description: Proximity probe 1 drops out (NaN) for 3 s on a noncontacting seal, film margin from the probes; transducer not OK, no contact alarm
preset: set1_no_contact
monitor: {film_source: probes}
duration: 8.0
faults:
  - {type: dropout, channel: probe_1, at: 2.0, duration: 3.0}
expect:
  - {never: WARN}
  - {final: OK}
