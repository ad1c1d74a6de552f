"""seal_rig's simulator side: the FMS face seal dynamics core and the rig around it.

Layers (docs/architecture.md); a module may import only the layers above its own:

* ``interface/`` -- the stream contract, the block format, parameter specs and files;
* ``core/`` -- the physics (no ROS);
* ``ros/`` -- the ROS 2 nodes and adapters (simulator, recorder, player, processes);
* ``app/`` -- the ``seal-rig`` command line, the rig orchestration, plots;
* ``testing/`` -- the harness for integration tests of consumers.

The public API of the core imports without ROS::

    from seal_sim_pkg import SealParameters, Simulation, summarize

Names are loaded on first use, so importing the package (as the monitor does for the
stream contract) does not load numba.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .core.analysis import summarize
    from .core.params import Derived, SealParameters, derive
    from .core.simulation import Series, Simulation
    from .interface.files import config_dir, preset_path
    from .interface.paramspec import ParameterError, ParamSpec

__all__ = [
    "Derived",
    "ParamSpec",
    "ParameterError",
    "SealParameters",
    "Series",
    "Simulation",
    "config_dir",
    "derive",
    "preset_path",
    "summarize",
]

_HOME = {
    "SealParameters": ".core.params",
    "Derived": ".core.params",
    "derive": ".core.params",
    "Simulation": ".core.simulation",
    "Series": ".core.simulation",
    "summarize": ".core.analysis",
    "ParameterError": ".interface.paramspec",
    "ParamSpec": ".interface.paramspec",
    "preset_path": ".interface.files",
    "config_dir": ".interface.files",
}


def __getattr__(name: str) -> Any:
    home = _HOME.get(name)
    if home is None:
        raise AttributeError(f"module 'seal_sim_pkg' has no attribute '{name}'")
    value = getattr(importlib.import_module(home, __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
