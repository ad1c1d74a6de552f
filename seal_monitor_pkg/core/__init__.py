"""The monitor core (no ROS).

Order tracking, spectra, Poincare sampling, contact indicators, alarm channels, settings,
offline analysis of recorded runs and run reports.
"""
