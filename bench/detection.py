"""Detection table of the monitor (docs/alarms.md): simulator and monitor as separate processes.

    .venv/bin/python bench/detection.py [--rtf 2.0] [--only NAME] [--json out.json]

For each scenario (the four presets and a speed ramp into and out of contact), clean
and with instrument noise on, runs the simulator node (paced at ``--rtf`` x wall time)
and the monitor node (config/monitor.yaml, sigma and C0 of the case) in their own
processes on a private ROS domain; this process listens to seal/contact_force (true
contact: axial asperity force > 1 mN), seal/tilt (shaft angle, for revolutions) and
seal/contact_alarm. Printed per run: true contact onset (rig time), alarm level reached,
detection latency in revolutions (onset -> first WARN / first ERROR), false alarms
(WARN/ERROR raised with no contact at or before it, and STALE after the start), and
for the ramp when the alarm cleared after contact ended.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import numpy as np

from seal_sim_pkg.core.params import SealParameters, config_dir, preset_path
from seal_sim_pkg.interface.contract import CONTACT_FORCE_THRESHOLD_N, LEVEL_NAMES

NOISE = {"probe_noise_std": 5.0e-8, "tilt_noise_std": 1.0e-6, "probe_resolution": 1.0e-8}
#: (label, preset, rig seconds, speed steps [(rig time s, target rad/s)], ramp rate rad/s^2)
SCENARIOS = [
    ("no contact", "set1_no_contact", 60.0, [], 0.0),
    ("light contact", "set1_light_contact", 10.0, [], 0.0),
    ("heavy contact", "set2_heavy_contact", 10.0, [], 0.0),
    ("flat face", "set1_flat_face", 10.0, [], 0.0),
    # the no-contact seal loses its film on the way up (~1360 rad/s) and regains it on the way
    # down only below ~770 rad/s (hysteresis), so the ramp goes 1000 -> 1500 -> 600 -> 1000 rad/s
    (
        "speed ramp 1000 -> 1500 -> 600 -> 1000 rad/s",
        "set1_no_contact",
        14.0,
        [(2.0, 1500.0), (4.5, 600.0), (9.0, 1000.0)],
        300.0,
    ),
]


def run_one(label, preset, seconds, steps, ramp_rate, noise: bool, rtf: float) -> dict:
    from diagnostic_msgs.msg import DiagnosticStatus
    from std_msgs.msg import Float64MultiArray

    from seal_sim_pkg.interface.blocks import unpack_block
    from seal_sim_pkg.interface.contract import TOPIC_ALARM, TOPIC_CONTACT, TOPIC_FILM, TOPIC_TILT
    from seal_sim_pkg.ros.qos import alarm_subscriber_qos, block_qos
    from seal_sim_pkg.testing import Listener, NodeProcess, apply_env, ros_env

    cfg = preset_path(preset)
    p = SealParameters.from_file(cfg)
    with tempfile.TemporaryDirectory() as tmp:
        env = ros_env(Path(tmp))
        apply_env(env)
        # the stream starts once the monitor and this listener are matched: nobody misses t = 0
        sim_args = [
            "--params-file",
            str(cfg),
            "-p",
            f"real_time_factor:={rtf}",
            "-p",
            "wait_for_subscribers:=2",
        ]
        if ramp_rate:
            sim_args += ["-p", f"speed_ramp_rate:={ramp_rate}"]
        if noise:
            for k, v in NOISE.items():
                sim_args += ["-p", f"{k}:={v}"]
        mon_args = [
            "--params-file",
            str(config_dir() / "monitor.yaml"),
            "-p",
            f"surface_sigma:={p.surface_sigma!r}",
            "-p",
            f"clearance:={p.clearance!r}",
        ]

        def contact_summary(msg):
            _, a = unpack_block(msg)
            over = a[:, 1] > CONTACT_FORCE_THRESHOLD_N
            return (
                float(a[0, 0]),
                float(a[-1, 0]),
                float(a[np.argmax(over), 0]) if over.any() else math.nan,
                float(a[len(over) - 1 - np.argmax(over[::-1]), 0]) if over.any() else math.nan,
            )

        def angle_summary(msg):
            _, a = unpack_block(msg)
            return a[::8, :2].copy()

        def alarm_view(m):
            lvl = m.level if isinstance(m.level, int) else m.level[0]
            vals = {kv.key: kv.value for kv in m.values}
            return (
                lvl,
                m.message,
                float(vals.get("data_time_s", "nan")),
                float(vals.get("onset_time_s", "nan")),
                {k[:-6]: v for k, v in vals.items() if k.endswith("_level") and k != "level"},
            )

        qos = alarm_subscriber_qos()
        with Listener("detection_bench") as L:
            contact = L.subscribe(Float64MultiArray, TOPIC_CONTACT, block_qos(), contact_summary)
            tilt = L.subscribe(Float64MultiArray, TOPIC_TILT, block_qos(), angle_summary)
            L.subscribe(
                Float64MultiArray, TOPIC_FILM, block_qos(), lambda m: None
            )  # counted by wait_for_subscribers
            alarms = L.subscribe(DiagnosticStatus, TOPIC_ALARM, qos, alarm_view)
            with (
                NodeProcess("monitor", mon_args, env, Path(tmp) / "mon.log"),
                NodeProcess("simulator", sim_args, env, Path(tmp) / "sim.log") as sim,
            ):
                pending = list(steps)
                t_wall0 = time.monotonic()
                while True:
                    time.sleep(0.05)
                    with L.lock:
                        t_now = contact[-1][1][1] if contact else 0.0
                    if pending and t_now >= pending[0][0]:
                        res = L.set_parameters("simulator", shaft_speed=pending.pop(0)[1])
                        assert res[0].successful, res[0].reason
                    if t_now >= seconds:
                        break
                    if time.monotonic() - t_wall0 > 60 + 5 * seconds / max(rtf, 0.5):
                        raise RuntimeError(
                            f"{label}: timed out at rig time {t_now:.2f} s\n{sim.log()[-2000:]}"
                        )
                time.sleep(1.5)  # let the monitor finish the last frames
            with L.lock:
                cs = [c for _, c in contact]
                ang = np.concatenate([a for _, a in tilt])
                al = [a for _, a in alarms]
    firsts = [c[2] for c in cs if not math.isnan(c[2])]
    lasts = [c[3] for c in cs if not math.isnan(c[3])]
    onset = min(firsts) if firsts else math.nan
    contact_end = max(lasts) if lasts else math.nan
    order = np.argsort(ang[:, 0])
    t_ang, unwrapped = ang[order, 0], np.unwrap(ang[order, 1])

    def revs_between(t0, t1):
        return float(
            (np.interp(t1, t_ang, unwrapped) - np.interp(t0, t_ang, unwrapped)) / (2 * math.pi)
        )

    # transitions (level changes) in data time
    trans, prev = [], None
    worst = {}
    rank = {"OK": 0, "WARN": 1, "ERROR": 2, "STALE": -1}
    for *_, per in al:
        for k, v in per.items():
            if rank.get(v, -1) > rank.get(worst.get(k, "OK"), 0):
                worst[k] = v
    for lvl, msg, t_data, t_on, _ in al:
        if lvl != prev:
            trans.append((lvl, msg, t_data, t_on))
            prev = lvl
    started = [i for i, tr in enumerate(trans) if tr[0] != 3]
    trans = trans[started[0] :] if started else []
    reached = max((tr[0] for tr in trans if tr[0] in (0, 1, 2)), default=None)
    first_warn = next((tr[2] for tr in trans if tr[0] in (1, 2)), math.nan)
    first_err = next((tr[2] for tr in trans if tr[0] == 2), math.nan)
    false_alarms = [tr for tr in trans if tr[0] in (1, 2) and (math.isnan(onset) or tr[2] < onset)]
    stale_after = [tr for tr in trans if tr[0] == 3]
    cleared = math.nan
    if steps and not math.isnan(contact_end):
        cleared = next((tr[2] for tr in trans if tr[0] == 0 and tr[2] > contact_end), math.nan)
    return {
        "scenario": label,
        "noise": noise,
        "onset_s": onset,
        "contact_end_s": contact_end,
        "level": LEVEL_NAMES.get(reached, "-"),
        "latency_warn_revs": revs_between(onset, first_warn)
        if not (math.isnan(onset) or math.isnan(first_warn))
        else math.nan,
        "latency_error_revs": revs_between(onset, first_err)
        if not (math.isnan(onset) or math.isnan(first_err))
        else math.nan,
        "false_alarms": len(false_alarms),
        "stale_after_start": len(stale_after),
        "cleared_after_contact_s": cleared - contact_end if not math.isnan(cleared) else math.nan,
        "rig_time_s": seconds,
        "raised_by": ", ".join(f"{k} {v}" for k, v in worst.items() if v in ("WARN", "ERROR")),
        "transitions": [(LEVEL_NAMES[tr[0]], round(tr[2], 4), tr[1]) for tr in trans],
    }


def fmt(v, spec="{:.2f}"):
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else spec.format(v)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rtf", type=float, default=2.0)
    ap.add_argument("--only", default=None, help="run only scenarios whose label contains this")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    rows = []
    print(
        "| scenario | noise | rig time (s) | true contact onset (s) | level reached "
        "| latency to WARN (rev) | latency to ERROR (rev) | indicators that alarmed | false alarms "
        "| STALE after start | cleared after contact ended (s) |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for sc in SCENARIOS:
        if args.only and args.only not in sc[0]:
            continue
        for noise in (False, True):
            r = run_one(*sc, noise=noise, rtf=args.rtf)
            rows.append(r)
            print(
                f"| {r['scenario']} | {'on' if noise else 'off'} | {r['rig_time_s']:g} "
                f"| {fmt(r['onset_s'], '{:.4f}')} | "
                f"{r['level']} | {fmt(r['latency_warn_revs'], '{:.1f}')} "
                f"| {fmt(r['latency_error_revs'], '{:.1f}')} | "
                f"{r['raised_by'] or '-'} | {r['false_alarms']} | {r['stale_after_start']} "
                f"| {fmt(r['cleared_after_contact_s'])} |",
                flush=True,
            )
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1, default=str))
    for r in rows:
        print(f"\n{r['scenario']} (noise {'on' if r['noise'] else 'off'}):")
        for tr in r["transitions"][:8]:
            print(f"  {tr[0]:5s} at t = {tr[1]:.4f} s: {tr[2][:140]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
