"""A scenario's monitor settings checked as the monitor node would check them (no ROS).

The runner gives the monitor ``config/monitor.yaml``, the seal's preset and the scenario's
``monitor:`` overrides (with the seal's own parameters the scenario changes); a value the node
would refuse is refused here, naming the scenario, before any node starts.
"""

from __future__ import annotations

from typing import Any

from seal_monitor_pkg.core.settings import MonitorSettings, load_monitor_file

from ..core.scenario import Scenario
from ..interface.contract import SHARED_SEAL_PARAMETERS
from ..interface.files import config_dir, preset_path
from ..interface.paramspec import ParameterError

__all__ = ["check_monitor_overrides", "flat_parameters"]


def flat_parameters(values: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested parameter mappings with ROS's dotted names (``film_margin.alert``)."""
    out: dict[str, Any] = {}
    for k, v in values.items():
        if isinstance(v, dict):
            out.update(flat_parameters(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def check_monitor_overrides(scenario: Scenario) -> None:
    """Refuse a scenario whose ``monitor:`` settings the monitor would not take (named)."""
    values = load_monitor_file(config_dir() / "monitor.yaml")
    values.update(load_monitor_file(preset_path(scenario.preset)))
    values.update(
        flat_parameters({k: v for k, v in scenario.set.items() if k in SHARED_SEAL_PARAMETERS})
    )
    values.update(flat_parameters(scenario.monitor))
    # the node's own parameters (not analysis settings), checked as the node checks them
    use_contact = values.pop("use_contact_channel", True)
    rate = values.pop("spectrum_rate_hz", 2.0)
    values.pop("hardware_id", None)
    where = f"scenario '{scenario.path.name}': monitor"
    if not isinstance(use_contact, bool):
        raise ParameterError(f"{where}: 'use_contact_channel' = {use_contact!r} must be true/false")
    if isinstance(rate, bool) or not isinstance(rate, (int, float)) or not 0 < rate <= 100:
        raise ParameterError(f"{where}: 'spectrum_rate_hz' = {rate!r} must be in (0, 100] Hz")
    try:
        MonitorSettings.from_flat(values)
    except (ParameterError, TypeError, ValueError) as exc:
        raise ParameterError(f"{where}: {exc}") from None
