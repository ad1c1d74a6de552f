"""Scores of the rig's own monitor over the scenario catalogue (the table in docs/alarm_testing.md).

Plays every scenario of ``config/scenarios`` on the rig (``seal-rig scenario run --all``), or
reads the results of such a run, and prints one markdown row per scenario: verdict, detection
latency in revolutions (and seconds) from the truth's contact onset, missed detection, false
alarms, level changes per minute (chattering), STALE correctness, and the wall time it took.

    .venv/bin/python bench/bench_scenarios.py --out /tmp/scores      # run the catalogue, then score
    .venv/bin/python bench/bench_scenarios.py --from /tmp/scores     # score an earlier run
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any


def _stale_verdict(result: dict[str, Any]) -> str:
    checks = [
        c
        for c in result["checks"]
        if c["expectation"].startswith("{") and "stale" in c["expectation"]
    ]
    if not checks:
        return "-"
    parts = []
    for c in checks:
        m = c["measured"]
        when = m.get("stale_after_s")
        rec = m.get("recovered_after_s")
        text = "yes" if c["passed"] else "NO"
        if when is not None:
            text += f" ({max(when, 0.0):.2f} s"
            text += f", OK {rec:.2f} s after)" if rec is not None else ")"
        parts.append(text)
    return "; ".join(parts)


def _missed(result: dict[str, Any]) -> str:
    alarm_checks = [
        c
        for c in result["checks"]
        if c["expectation"].startswith("{") and "alarm:" in c["expectation"]
    ]
    if not result["contact_spans"]:
        return "-"
    if not alarm_checks:
        return "no" if result["detection_latency_s"] is not None else "yes"
    return "yes" if any(not c["passed"] for c in alarm_checks) else "no"


def row(result: dict[str, Any]) -> str:
    """One markdown table row of a scenario's result.json."""
    lat_r, lat_s = result["detection_latency_revs"], result["detection_latency_s"]
    latency = "-" if lat_r is None else f"{lat_r:.1f} ({lat_s:.3f} s)"
    verdict = "pass" if result["passed"] else "**FAIL**"
    return (
        f"| `{result['name']}` | {verdict} | {latency} | {_missed(result)} | "
        f"{result['false_alarms']} | {result['level_changes_per_min']:.1f} | "
        f"{_stale_verdict(result)} | {result['wall_time_s']:.1f} |"
    )


def table(folder: Path) -> list[str]:
    """The markdown table of every result.json under ``folder``."""
    results = [json.loads(p.read_text()) for p in sorted(folder.glob("*/result.json"))]
    lines = [
        "| scenario | verdict | detection latency, rev (s) | missed | false alarms | "
        "level changes / min | STALE when expected | wall s |",
        "|---|---|---|---|---|---|---|---|",
    ]
    lines += [row(r) for r in results]
    passed = sum(r["passed"] for r in results)
    wall = sum(r["wall_time_s"] for r in results)
    slowest = max(results, key=lambda r: r["wall_time_s"]) if results else None
    lines.append("")
    lines.append(
        f"{passed} of {len(results)} scenarios pass; {wall / 60:.1f} min of wall time in all"
        + (
            f"; the slowest: `{slowest['name']}` ({slowest['wall_time_s']:.1f} s)"
            if slowest
            else ""
        )
    )
    return lines


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument("--out", help="run the whole catalogue into this (new) folder, then score it")
    g.add_argument("--from", dest="from_", help="score the results already in this folder")
    args = ap.parse_args()
    if args.out:
        from seal_sim_pkg.app.scenario import run_catalogue
        from seal_sim_pkg.core.scenario import catalogue

        t0 = time.monotonic()
        run_catalogue(catalogue(), Path(args.out), junit=Path(args.out) / "results.xml", echo=print)
        print(f"catalogue played in {(time.monotonic() - t0) / 60:.1f} min", file=sys.stderr)
    folder = Path(args.out or args.from_)
    print("\n".join(table(folder)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
