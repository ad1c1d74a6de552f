"""seal_rig's monitor: contact detection and alarms, in the manner of a machinery protection system.

Layers (docs/architecture.md):

* ``core/`` -- the analyser, alarm channels, settings, offline analysis of bags and run
  reports (no ROS);
* ``ros/`` -- the ``monitor`` node, a thin adapter over the core.

The public API imports without ROS::

    from seal_monitor_pkg import SealAnalyser, MonitorSettings
"""

from __future__ import annotations

from .core.alarms import AlarmChannel, AlarmEvent, Setpoints
from .core.analyser import SealAnalyser, Spectrum, Status
from .core.settings import INDICATORS, MonitorSettings, SettingsError

__all__ = [
    "INDICATORS",
    "AlarmChannel",
    "AlarmEvent",
    "MonitorSettings",
    "SealAnalyser",
    "Setpoints",
    "SettingsError",
    "Spectrum",
    "Status",
]
