name: probe_drift
description: Proximity probe 2 drifts towards the rotor at 1 um/s for 4 s on a noncontacting seal, film margin from the probes; the probe is implausible, not a contact
preset: set1_no_contact
monitor: {film_source: probes}
duration: 8.0
faults:
  - {type: drift, channel: probe_2, at: 2.0, duration: 4.0, rate: -1.0e-6}
expect:
  - {never: WARN}
  - {final: OK}
