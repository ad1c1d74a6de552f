"""``seal-rig run``: the whole rig from one command (the job a launch file does).

Starts the rig's nodes as separate processes on a private ROS domain (localhost-only
discovery), shows a live status line (rig time, achieved real-time factor, h_min,
contact force, alarm level when a monitor runs), and stops everything cleanly after
the requested rig time or on Ctrl-C. Node logs go to ``DIR/logs/``.
"""

from __future__ import annotations

import json
import math
import signal
import sys
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from types import FrameType
from typing import Any, TextIO

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from std_msgs.msg import Float64MultiArray

from seal_monitor_pkg.core.offline import analyze_to_dir

from ..core.params import PARAMETER_SPECS, SIMULATOR_NODE_SPECS, SealParameters, load_parameter_file
from ..interface.blocks import unpack_block
from ..interface.contract import (
    LEVEL_NAMES,
    NODE_MONITOR,
    NODE_RECORDER,
    NODE_SIMULATOR,
    SHARED_SEAL_PARAMETERS,
    SIMULATOR_HARDWARE_ID,
    TOPIC_ALARM,
    TOPIC_CONTACT,
    TOPIC_DIAGNOSTICS,
    TOPIC_FILM,
    absolute,
)
from ..interface.files import config_dir, output_dir, preset_path
from ..interface.paramspec import ParameterError
from ..ros.listener import Listener
from ..ros.processes import DomainLock, NodeProcess, apply_env, claim_domain, ros_env
from ..ros.qos import alarm_subscriber_qos, block_qos, diagnostics_qos

__all__ = ["run_rig"]


def _ros_overrides(overrides: dict[str, str]) -> list[str]:
    out: list[str] = []
    for name, value in overrides.items():
        if name not in PARAMETER_SPECS and name not in SIMULATOR_NODE_SPECS:
            raise ParameterError(f"unknown parameter '{name}' in --set; see docs/parameters.md")
        spec = PARAMETER_SPECS[name] if name in PARAMETER_SPECS else SIMULATOR_NODE_SPECS[name][0]
        value = str(value).strip()
        if spec.choices is None and not spec.integer:
            # ROS types "-p x:=0" (and "[0, 90]") as integers and refuses them for a double
            # parameter
            if _is_integer_literal(value):
                value += ".0"
            elif value.startswith("[") and value.endswith("]"):
                items = [v.strip() for v in value[1:-1].split(",") if v.strip()]
                value = (
                    "[" + ", ".join(v + ".0" if _is_integer_literal(v) else v for v in items) + "]"
                )
        out += ["-p", f"{name}:={value}"]
    return out


def _is_integer_literal(text: str) -> bool:
    try:
        int(text)
    except ValueError:
        return False
    return True


def _check_alive(procs: Iterable[NodeProcess]) -> None:
    for p in procs:
        if not p.alive():
            raise RuntimeError(
                f"{p.name} exited with code {p.proc.returncode}; "
                f"see {p.log_path}:\n{p.log()[-2000:]}"
            )


def _block_summary(msg: Any, extreme: Callable[[np.ndarray], Any]) -> tuple[float, float, float]:
    """(last t, last value, extreme over the block) of a block's second channel."""
    rows = unpack_block(msg)[1]
    return float(rows[-1, 0]), float(rows[-1, 1]), float(extreme(rows[:, 1]))


def _validate_before_start(cfg: Path, overrides: dict[str, str]) -> SealParameters:
    """Refuse bad model parameters here, before any process starts."""
    values = load_parameter_file(cfg)
    values.update({k: v for k, v in overrides.items() if k in PARAMETER_SPECS})
    return SealParameters.from_mapping(values)


class _Status:
    def __init__(self, stream: TextIO = sys.stderr) -> None:
        self.stream = stream
        self.tty = stream.isatty()
        self.last = 0.0

    def show(self, line: str, force: bool = False) -> None:
        now = time.monotonic()
        if not force and now - self.last < (0.25 if self.tty else 5.0):
            return
        self.last = now
        if self.tty:
            self.stream.write("\r" + line[:150].ljust(150))
        else:
            self.stream.write(line + "\n")
        self.stream.flush()

    def done(self) -> None:
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()


def _foreign_nodes(tmp: Path, domain_id: int, wait_s: float = 0.5) -> list[str]:
    """Nodes already on ``domain_id`` (localhost discovery), seen within ``wait_s``."""
    apply_env(ros_env(tmp, domain_id))
    with Listener("seal_rig_domain_probe") as probe:
        time.sleep(wait_s)  # discovery: median 0.08 s on this machine (docs/ros_from_pypi.md)
        names = probe.node.get_node_names()
    return sorted(n for n in names if n != "seal_rig_domain_probe")


def free_domain(requested: int | None, tmp: Path, attempts: int = 8) -> DomainLock:
    """A ROS domain for one run: locked against other seal_rig runs and with no node on it.

    ``requested`` (``--domain``) must be free or the run is refused, naming what is on it.
    """
    held: list[DomainLock] = []
    try:
        for _ in range(attempts):
            lock = claim_domain(requested, avoid=[h.domain_id for h in held])
            foreign = _foreign_nodes(tmp, lock.domain_id)
            if not foreign:
                return lock
            held.append(lock)
            if requested is not None:
                raise ParameterError(
                    f"ROS domain {requested} is in use: nodes {', '.join(foreign)} run on it; "
                    "choose another --domain (or none: a free one is picked)"
                )
        raise RuntimeError(f"no free ROS domain found in {attempts} attempts")
    finally:
        for h in held:
            h.release()


def run_rig(
    config: str,
    duration_s: float,
    out_dir: Path,
    overrides: dict[str, str] | None = None,
    domain_id: int | None = None,
    monitor_config: Path | None = None,
) -> dict[str, Any]:
    """Run the rig for ``duration_s`` seconds of rig time; returns the run's summary dict."""
    overrides = dict(overrides or {})
    cfg = preset_path(config)
    params = _validate_before_start(cfg, overrides)
    if not (duration_s > 0 and math.isfinite(duration_s)):
        raise ParameterError(
            f"--duration = {duration_s!r} is out of range: must be > 0 s (rig time)"
        )
    output_dir(out_dir)
    output_dir(out_dir / "logs")
    domain = free_domain(domain_id, out_dir)
    env = ros_env(out_dir, domain.domain_id)
    apply_env(env)

    # the stream starts once the monitor and the recorder are matched on every block topic:
    # both see the run from t = 0
    sim_args = [
        "--params-file",
        str(cfg),
        "-p",
        "wait_for_subscribers:=2",
        *_ros_overrides(overrides),
    ]
    bag_dir = out_dir / "bag"
    rec_args = ["-p", f"bag_path:={bag_dir}"]
    # the monitor reads the preset too: its '/**' section holds the seal's sigma and C0
    mon_args = [
        "--params-file",
        str(monitor_config or (config_dir() / "monitor.yaml")),
        "--params-file",
        str(cfg),
        *_ros_overrides({k: v for k, v in overrides.items() if k in SHARED_SEAL_PARAMETERS}),
    ]
    status = _Status()
    interrupted = False
    stop_reason = "duration reached"
    print(
        f"seal-rig run: ROS domain {env['ROS_DOMAIN_ID']}: {cfg.stem} for {duration_s:g} s of "
        f"rig time; logs in {out_dir / 'logs'}",
        file=sys.stderr,
    )

    def _sigint(
        signum: int, frame: FrameType | None
    ) -> None:  # Ctrl-C: stop cleanly, keep what was recorded
        nonlocal interrupted
        interrupted = True

    old = signal.signal(signal.SIGINT, _sigint)
    procs: list[NodeProcess] = []
    alarm_events: list[dict[str, Any]] = []
    latest: dict[str, object] = {"h_min": math.nan, "f_z": math.nan}
    try:
        with Listener("seal_rig_run") as L:
            # only a few numbers per block are kept (t, last value, extreme): hours of rig time
            # stay small
            film = L.subscribe(
                Float64MultiArray, TOPIC_FILM, block_qos(), lambda m: _block_summary(m, np.min)
            )
            contact = L.subscribe(
                Float64MultiArray, TOPIC_CONTACT, block_qos(), lambda m: _block_summary(m, np.max)
            )
            diags = L.subscribe(DiagnosticArray, TOPIC_DIAGNOSTICS, diagnostics_qos())
            alarms = L.subscribe(DiagnosticStatus, TOPIC_ALARM, alarm_subscriber_qos())
            procs.append(
                NodeProcess(
                    NODE_RECORDER, rec_args, env, out_dir / "logs" / "recorder.log"
                ).__enter__()
            )
            procs.append(
                NodeProcess(
                    NODE_MONITOR, mon_args, env, out_dir / "logs" / "monitor.log"
                ).__enter__()
            )

            # the recorder must hold the monitor's alarm stream before data flows (transient-local
            # depth 1 would give a late match only the latest state)
            def matched() -> bool:
                if interrupted:
                    raise KeyboardInterrupt
                _check_alive(procs)
                subs = {
                    i.node_name
                    for i in L.node.get_subscriptions_info_by_topic(absolute(TOPIC_ALARM))
                }
                pubs = {
                    i.node_name for i in L.node.get_publishers_info_by_topic(absolute(TOPIC_ALARM))
                }
                return NODE_RECORDER in subs and NODE_MONITOR in pubs

            L.wait_for(
                matched, timeout=120, what=f"recorder and monitor on {absolute(TOPIC_ALARM)}"
            )
            time.sleep(0.5)
            sim_proc = NodeProcess(
                NODE_SIMULATOR, sim_args, env, out_dir / "logs" / "simulator.log"
            ).__enter__()
            procs.append(sim_proc)
            t_start = time.monotonic()
            first = None
            sim_t = 0.0
            h_min_seen, f_max_seen = math.inf, 0.0
            alarm_level = None
            diag_list: list = []
            while True:
                time.sleep(0.05)
                _check_alive(procs)
                with L.lock:  # take what arrived and drop it from the listener's boxes
                    new_film, new_contact, new_alarms = film[:], contact[:], alarms[:]
                    diag_list = (diag_list + diags[:])[-5:]
                    for box in (film, contact, alarms, diags):
                        box.clear()
                for _, m in new_alarms:
                    lvl = m.level if isinstance(m.level, int) else m.level[0]
                    vals = {kv.key: kv.value for kv in m.values}
                    if lvl != alarm_level:
                        alarm_events.append(
                            {
                                "level": LEVEL_NAMES[lvl],
                                "data_time_s": float(vals.get("data_time_s", "nan")),
                                "onset_time_s": float(vals.get("onset_time_s", "nan")),
                                "message": m.message,
                            }
                        )
                    alarm_level = lvl
                for _, (t_last, h_last, h_block_min) in new_film:
                    h_min_seen = min(h_min_seen, h_block_min)
                    latest["h_min"] = h_last
                    sim_t = t_last
                for _, (_, _, f_block_max) in new_contact:
                    f_max_seen = max(f_max_seen, f_block_max)
                    latest["f_z"] = f_block_max
                if first is None and new_film:
                    first = time.monotonic()
                    print(f"streaming after {first - t_start:.1f} s start-up", file=sys.stderr)
                rtf, sim_msg = math.nan, ""
                for _, d in diag_list:
                    for st in d.status:
                        if st.hardware_id == SIMULATOR_HARDWARE_ID:
                            vals = {kv.key: kv.value for kv in st.values}
                            rtf = float(vals.get("achieved_real_time_factor", "nan"))
                            lvl = st.level if isinstance(st.level, int) else st.level[0]
                            sim_msg = "" if lvl == 0 else f"  simulator: {st.message}"
                status.show(
                    f"rig time {sim_t:8.3f} / {duration_s:g} s  x{rtf:5.2f} real time  "
                    f"h_min {latest['h_min'] / params.clearance:6.3f} C0 "
                    f"({latest['h_min'] / params.surface_sigma:5.2f} sigma)  "
                    f"contact force {latest['f_z']:8.3f} N  "
                    f"alarm {LEVEL_NAMES.get(alarm_level, '-')}{sim_msg}"
                )
                if sim_t >= duration_s:
                    break
                if interrupted:
                    stop_reason = "interrupted (Ctrl-C)"
                    break
                if first is None and time.monotonic() - t_start > 120:
                    raise RuntimeError(
                        "the simulator published nothing within 120 s; see "
                        + str(sim_proc.log_path)
                    )
            status.show(f"rig time {sim_t:8.3f} s: {stop_reason}", force=True)
            status.done()
    finally:
        # simulator first; then let the monitor and the recorder take what is in flight
        for p in reversed(procs):
            p.__exit__(None, None, None)
            if p.name == NODE_SIMULATOR:
                time.sleep(1.0)
        signal.signal(signal.SIGINT, old)
        domain.release()
    summary = {
        "config": cfg.stem,
        "duration_s": duration_s,
        "rig_time_s": sim_t,
        "stop_reason": stop_reason,
        "ros_domain_id": int(env["ROS_DOMAIN_ID"]),
        "h_min_over_C0_min": h_min_seen / params.clearance if math.isfinite(h_min_seen) else None,
        "h_min_over_sigma_min": h_min_seen / params.surface_sigma
        if math.isfinite(h_min_seen)
        else None,
        "contact_force_max_N": f_max_seen,
        "exit_codes": {p.name: p.proc.returncode for p in procs},
        # as seen by this process; replaced by the bag's when recorded
        "live_alarm_events": alarm_events,
    }
    if (bag_dir / "metadata.yaml").is_file():
        print("writing the report ...", file=sys.stderr)
        offline = analyze_to_dir(
            bag_dir,
            out_dir,
            monitor_config,
            {"surface_sigma": params.surface_sigma, "clearance": params.clearance},
            title=cfg.stem,
        )
        summary.update(
            offline
        )  # offline figures, offline alarm_events and the bag's live_alarm_events
        summary["bag_path"] = str(bag_dir)
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2, default=float))
    return summary
