"""What ``launch/seal_rig.launch.py`` gives each node, worked out without ROS (and tested so).

The launch file declares :data:`ARGUMENTS` and hands their values to :func:`rig_launch`, which
checks them (a bad value is named before anything starts) and returns each node's parameters,
the namespace and the remappings:

* ``config``: a preset name or a params file. Its ``simulator`` section (with ``/**``) goes to
  the simulator, its ``/**`` section (the seal's roughness, clearance, dam, probes) to the
  monitor as well, so the monitor is set for the same seal;
* ``monitor_config``: the monitor's params file (default the package's ``monitor.yaml``);
* ``namespace``: the rig's nodes and topics under it (``/rig1/seal/tilt``); ``/diagnostics``
  and ``/clock`` are remapped into it too, so two rigs on one domain stay apart (the monitor
  reads the simulator's diagnostics, and two clocks on one ``/clock`` would fight);
* ``record``/``bag``: the recorder too, into that folder (the namespace's topics);
* ``pace``: the simulator's ``real_time_factor`` (``0``: as fast as possible); ``use_sim_time``:
  the monitor and the recorder follow the simulator's ``/clock`` (published when ``pace`` is
  not 1; the simulator is the clock, so it keeps wall time itself);
* ``paused``: the simulator starts paused (``start_paused``): the stream begins on
  ``seal/pause`` false, once a test has its subscriptions matched;
* ``scenario``: a catalogue scenario (or file) played by the simulator itself: its preset,
  ``set:`` values, timeline of operating changes, instrument faults and end time, and the
  monitor's ``monitor:`` settings; the ground truth is on ``seal/truth`` as always. A
  scenario's service calls (``alarm_reset``, ``restart_simulator``, ``reset``) need a runner:
  they are left out, and said so (``seal-rig scenario run`` plays them).

Parameters go to the nodes as values, not as the files themselves: a preset's sections are named
``simulator:`` and ``monitor:``, which rcl does not match to a namespaced node
(``/rig1/simulator``).

:func:`sigint_through_launch_loop` is for the ``ros2 launch`` process itself: the launch file
has it take SIGINT through launch's event loop alone.
"""

from __future__ import annotations

import math
import re
import signal
import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from ..core.scenario import load_scenario, simulator_timeline
from ..interface.contract import (
    NODE_MONITOR,
    NODE_RECORDER,
    NODE_SIMULATOR,
    RECORDED_TOPICS,
    SERVICE_PAUSE,
    SHARED_SEAL_PARAMETERS,
    TOPIC_CLOCK,
    TOPIC_DIAGNOSTICS,
    TOPIC_TILT,
    TOPIC_TRUTH,
)
from ..interface.files import config_dir, load_ros_parameters, preset_path
from ..interface.paramspec import ParameterError
from .monitor_overrides import check_monitor_overrides, flat_parameters

__all__ = ["ARGUMENTS", "NodeLaunch", "RigLaunch", "rig_launch", "sigint_through_launch_loop"]

#: the launch arguments: name -> (default, description); ``--show-args`` prints these
ARGUMENTS: dict[str, tuple[str, str]] = {
    "config": (
        "set2_heavy_contact",
        "the seal: a preset name (share/seal_rig/config) or a params file; its '/**' section "
        "(the seal's sigma, C0, dam, probes) goes to the monitor too. Ignored with scenario:=",
    ),
    "monitor_config": (
        "",
        "the monitor's params file (default: share/seal_rig/config/monitor.yaml)",
    ),
    "namespace": (
        "",
        f"namespace of the rig's nodes and topics (e.g. rig1: /rig1/{TOPIC_TILT}); "
        f"{TOPIC_DIAGNOSTICS} and {TOPIC_CLOCK} go into it too, so two rigs on one domain stay "
        "apart",
    ),
    "record": ("false", "also start the recorder (rosbag2 MCAP bag): true or false"),
    "bag": ("seal_rig_bag", "the bag folder when record:=true (must not exist or be empty)"),
    "pace": (
        "",
        "the simulator's real_time_factor: 1 = wall time, 0 = as fast as possible, 4 = four "
        "times wall time (default: 1; a scenario's own pace with scenario:=)",
    ),
    "use_sim_time": (
        "false",
        f"the monitor and the recorder follow the simulator's {TOPIC_CLOCK} (true needs pace "
        f"other than 1: the simulator publishes {TOPIC_CLOCK} only then)",
    ),
    "paused": (
        "false",
        f"start the simulator paused: its stream begins on the {SERVICE_PAUSE} service "
        "(std_srvs/SetBool, data false), e.g. once a test's subscriptions are matched",
    ),
    "scenario": (
        "",
        "play a catalogue scenario (name or file, see seal-rig scenario list): its seal, "
        f"timeline and instrument faults; ground truth on {TOPIC_TRUTH}. Service calls of its "
        "timeline are left out (seal-rig scenario run plays them)",
    ),
}


def _sigint_seen_by_the_loop(signum: int, frame: object) -> None:
    """SIGINT in ``ros2 launch``'s process: nothing here (launch's loop takes it, its wakeup fd)."""


def sigint_through_launch_loop() -> bool:
    """Have the ``ros2 launch`` process take SIGINT through launch's event loop alone.

    launch handles SIGINT on its asyncio loop, where a wakeup fd brings it (the shutdown, then
    SIGINT to each process), and ignores the KeyboardInterrupt that Python's default handler
    raises as well. That exception can strike inside asyncio's own code, between a future's
    result and the wakeup of the task that awaits it (CPython's bpo-39622): launch's event task
    is never woken, the shutdown is never processed, and launch waits for good after its
    processes have ended (seen once after ``timeout -s INT``, which signals launch and its whole
    process group; a SIGINT every 2 ms for 1 s hung 16 of 20 launches of three ``sleep``). A
    Python handler that does nothing raises nothing, and the wakeup fd is still written (the C
    handler writes it for any Python handler; not for ``SIG_IGN``). Put in place of Python's
    default handler only (not over one its user set), from the main thread (where launch runs);
    returns whether it was.
    """
    if threading.current_thread() is not threading.main_thread():
        return False
    if signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        return False
    signal.signal(signal.SIGINT, _sigint_seen_by_the_loop)
    return True


_NAMESPACE = re.compile(r"^/?[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*$")


@dataclass
class NodeLaunch:
    """One node of the rig as the launch file starts it."""

    executable: str
    parameters: dict[str, Any]


@dataclass
class RigLaunch:
    """The rig's nodes, their namespace and remappings, and what to tell the user."""

    nodes: list[NodeLaunch]
    namespace: str = ""
    remappings: list[tuple[str, str]] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def node(self, executable: str) -> NodeLaunch:
        """The node started from ``executable`` (KeyError if it is not started)."""
        for n in self.nodes:
            if n.executable == executable:
                return n
        raise KeyError(executable)


def _bool(name: str, text: str) -> bool:
    value = text.strip().lower()
    if value in ("true", "1", "yes", "on"):
        return True
    if value in ("false", "0", "no", "off", ""):
        return False
    raise ParameterError(f"launch argument '{name}' = {text!r} must be true or false")


def _double(value: Any) -> Any:
    """Whole numbers of double parameters as doubles (the node also takes them; ROS alone not)."""
    if isinstance(value, bool):
        return value
    if isinstance(value, int):
        return float(value)
    if isinstance(value, list):
        return [_double(v) for v in value]
    return value


def _flow(value: Any) -> str:
    return yaml.safe_dump(value, default_flow_style=True, width=10**6).strip()


def rig_launch(
    config: str = ARGUMENTS["config"][0],
    monitor_config: str = "",
    namespace: str = "",
    record: str = "false",
    bag: str = ARGUMENTS["bag"][0],
    pace: str = "",
    use_sim_time: str = "false",
    paused: str = "false",
    scenario: str = "",
) -> RigLaunch:
    """The rig for these launch-argument values (all text, as launch gives them); see above."""
    recording = _bool("record", record)
    sim_time = _bool("use_sim_time", use_sim_time)
    start_paused = _bool("paused", paused)
    ns = namespace.strip().strip("/")
    if ns and not _NAMESPACE.match(ns):
        raise ParameterError(
            f"launch argument 'namespace' = {namespace!r} is not a ROS namespace: names of "
            "letters, digits and '_', not starting with a digit, separated by '/'"
        )
    notes: list[str] = []
    sc = load_scenario(scenario) if scenario.strip() else None
    preset = preset_path(sc.preset if sc is not None else config)
    monitor_file = Path(monitor_config) if monitor_config.strip() else config_dir() / "monitor.yaml"
    if not monitor_file.is_file():
        raise ParameterError(f"launch argument 'monitor_config' = '{monitor_file}' is not a file")

    if pace.strip():
        try:
            rtf = float(pace)
        except ValueError:
            rtf = math.nan
        if not 0.0 <= rtf <= 1.0e3:
            raise ParameterError(
                f"launch argument 'pace' = {pace!r} is out of range: must be a number in "
                "[0, 1000] (1 = wall time, 0 = as fast as possible)"
            )
    else:
        rtf = float(sc.pace) if sc is not None else 1.0
    if sim_time and rtf == 1.0:
        raise ParameterError(
            "launch argument 'use_sim_time' = true needs 'pace' other than 1: paced to wall time "
            f"the simulator publishes no {TOPIC_CLOCK}"
        )

    sim = {k: _double(v) for k, v in load_ros_parameters(preset, NODE_SIMULATOR).items()}
    mon = {
        **load_ros_parameters(monitor_file, NODE_MONITOR),
        # the seal's own parameters: the preset's '/**' section
        **{
            k: _double(v)
            for k, v in load_ros_parameters(preset, NODE_MONITOR).items()
            if k in SHARED_SEAL_PARAMETERS
        },
    }
    if sc is not None:
        check_monitor_overrides(sc)  # a value the monitor would refuse, named before it starts
        steps, faults = simulator_timeline(sc)
        steps = [s for s in steps if not s.get("hold")]  # the runner's holds for its calls
        sim.update({k: _double(v) for k, v in sc.set.items()})
        sim["end_time"] = float(sc.duration_s)
        sim["instrument_faults"] = _flow(faults) if faults else ""
        sim["schedule"] = _flow(steps) if steps else ""
        mon.update(
            flat_parameters(
                {
                    **{k: _double(v) for k, v in sc.set.items() if k in SHARED_SEAL_PARAMETERS},
                    **sc.monitor,
                }
            )
        )
        notes.append(
            f"scenario {sc.name}: {preset.stem}, {sc.duration_s:g} s of rig time at x{rtf:g}, "
            f"{len(steps)} operating change(s), {len(faults)} instrument fault(s); then the "
            "last operating point held at wall-clock pace"
        )
        if sc.calls:
            calls = ", ".join(f"{c.call} at {c.at:g} s" for c in sc.calls)
            notes.append(
                f"scenario {sc.name}: service calls left out ({calls}); "
                f"seal-rig scenario run {sc.name} plays them"
            )
    sim["real_time_factor"] = rtf
    if start_paused:
        sim["start_paused"] = True
    # the stream starts once every consumer is matched on every block topic: the monitor and
    # the bag see the run from its first block
    sim["wait_for_subscribers"] = 2 if recording else 1
    if sim_time:
        mon["use_sim_time"] = True
    nodes = [NodeLaunch(NODE_SIMULATOR, sim), NodeLaunch(NODE_MONITOR, mon)]
    remappings: list[tuple[str, str]] = []
    prefix = f"/{ns}" if ns else ""
    if ns:
        remappings = [(TOPIC_DIAGNOSTICS, TOPIC_DIAGNOSTICS[1:]), (TOPIC_CLOCK, TOPIC_CLOCK[1:])]
    if recording:
        rec: dict[str, Any] = {"bag_path": str(Path(bag).expanduser().resolve())}
        if ns:
            rec["topics"] = [prefix + t for t in RECORDED_TOPICS]
        if sim_time:
            rec["use_sim_time"] = True
        nodes.append(NodeLaunch(NODE_RECORDER, rec))
    return RigLaunch(nodes, ns, remappings, notes)
