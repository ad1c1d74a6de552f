# seal_rig monitor: contact indicators, alarm setpoints and analysis settings.
# Why these defaults: docs/alarms.md. All values SI; times are data time (s) except stale_timeout_s (wall).
# The seal's surface_sigma and clearance come from the seal's preset (its '/**' section): pass it too,
# e.g. --params-file config/monitor.yaml --params-file config/set2_heavy_contact.yaml. Without it the
# monitor assumes set 1 (7e-7 m, 5e-6 m) and says so when the simulator reports other values.
monitor:
  ros__parameters:
    # analysis
    samples_per_revolution: 64     # order tracking
    spectrum_revolutions: 8        # revolutions per spectrum segment (order resolution 1/8)
    spectrum_averages: 4           # segments averaged, 50 % overlap
    max_order: 10                  # published spectrum range
    poincare_points: 32            # once-per-revolution points for the scatter measure
    harmonic_threshold: 0.02       # harmonic counted above 2 % of the order-1 amplitude
    # alarm semantics
    on_delay_s: 0.0                # a setpoint must be violated this long (frames are 10 ms)
    off_delay_s: 1.0               # back inside setpoint - deadband this long to clear
    latching: false                # true: hold alarms until seal/alarm_reset
    stale_timeout_s: 1.0           # no data this long (wall) -> STALE
    keyphasor_timeout_s: 0.5       # no revolution this long -> STALE (keyphasor lost)
    stuck_time_s: 0.5              # a channel exactly constant this long -> STALE (stuck)
    clock_fault_hold_s: 0.5        # data clock went back / repeated -> STALE until it ran this long
    # transducer OK ranges: a channel outside its range is not OK -> STALE, never a contact alarm
    tilt_ok_max_rad: 0.05          # |gamma_xi|, |gamma_eta|
    gap_ok_min_C0: -1.0            # h_min and the probe gaps, in units of C0
    gap_ok_max_C0: 400.0           # 2 mm at C0 = 5 um: a proximity probe's linear range
    contact_force_ok_max_N: 1.0e5
    # the meter stream (seal/meters; optional): torque baseline and temperature-rate window
    torque_baseline_s: 10.0        # time constant of the apparent-viscosity baseline (torque_rise)
    temperature_rate_window_s: 1.0 # least-squares window of the face temperature's rate
    # the film margin's source: h_min (the model's channel) or probes (the plane through the
    # proximity probes, over the dam with the known coning: what a real bench has)
    film_source: h_min
    probe_consistency_C0: 0.1      # a probe this far (in C0) from what the other channels imply is not OK
    use_contact_channel: true      # analyse seal/contact_force (load / AE channel)
    hardware_id: seal_rig
    spectrum_rate_hz: 2.0
    # indicators: alert (WARN) and danger (ERROR) setpoints, deadband for clearing
    film_margin:                   # h_min / sigma, low is bad
      alert: 4.0
      danger: 3.0
      deadband: 0.25
      enabled: true
    contact_force:                 # N, high is bad
      alert: 1.0
      danger: 50.0
      deadband: 0.5
      enabled: true
    nonsync_fraction:              # energy away from integer orders / all energy, high is bad
      alert: 0.05
      danger: 0.15
      deadband: 0.01
      enabled: true
    harmonic_count:                # integer orders 2..20 above harmonic_threshold, high is bad
      alert: 2.0
      danger: 4.0
      deadband: 0.5
      enabled: true
    poincare_scatter:              # relative return error of the Poincare points, high is bad
      alert: 0.02
      danger: 0.08
      deadband: 0.005
      enabled: true
    torque_rise:                   # friction torque / (n J) over its running baseline - 1, high is bad
      alert: 0.15                  # live without contact up to 0.102 (docs/alarms.md)
      danger: 0.5
      deadband: 0.02
      enabled: true
    temperature_rate:              # face temperature rate of rise (K/s), high is bad
      alert: 4.0
      danger: 10.0
      deadband: 0.5
      enabled: true
