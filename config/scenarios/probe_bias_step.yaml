name: probe_bias_step
description: Proximity probe 0 reads 2 um less from 2 s on (a loose mount) on a noncontacting seal, film margin from the probes; no contact alarm
preset: set1_no_contact
monitor: {film_source: probes}
duration: 6.0
faults:
  - {type: bias, channel: probe_0, at: 2.0, offset: -2.0e-6}
expect:
  - {never: WARN}
