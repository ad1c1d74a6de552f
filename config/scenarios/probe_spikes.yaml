name: probe_spikes
description: Proximity probe 1 picks up 3 um spikes at 50 Hz for 3 s on a noncontacting seal, film margin from the probes; no contact alarm
preset: set1_no_contact
monitor: {film_source: probes}
duration: 7.0
faults:
  - {type: spikes, channel: probe_1, at: 2.0, duration: 3.0, amplitude: 3.0e-6, rate_hz: 50.0}
expect:
  - {never: WARN}
  - {final: OK}
