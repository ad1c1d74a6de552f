"""First start of a fresh install: seconds from `ros2 run` to the first block on seal/tilt.

Builds this tree four ways into a temporary folder -- colcon build and pip install, each with
the build-time compile of the numba kernels (the default) and without it (SEAL_RIG_PRECOMPILE=0,
the baseline: what every fresh install did before) -- then starts the simulator from each
install twice: cold (the first start after the install) and warm (the second). The clock runs
from the process's start to the first seal/tilt block this process receives (an in-process
listener on a private ROS domain); the simulator streams at once (wait_for_subscribers 0).

    .venv/bin/python bench/bench_first_start.py            # needs colcon; ros2 for the colcon rows
    .venv/bin/python bench/bench_first_start.py --only colcon

Prints the build times, each start, and the ratio of each start to the baseline's cold start.
"""

from __future__ import annotations

import argparse
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from seal_sim_pkg.interface.contract import TOPIC_TILT
from seal_sim_pkg.ros.processes import claim_domain, ros_env

BIN = Path(sys.executable).parent


def _env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["PATH"] = os.pathsep.join([str(BIN), env.get("PATH", "")])
    if (Path(sys.prefix) / "share" / "ament_index").is_dir():
        env["AMENT_PREFIX_PATH"] = sys.prefix
    return env


def build_colcon(root: Path, precompile: bool) -> tuple[float, dict[str, str], list[str]]:
    env = dict(_env(), SEAL_RIG_PRECOMPILE="1" if precompile else "0")
    t0 = time.monotonic()
    subprocess.run(
        [
            shutil.which("colcon", path=env["PATH"]) or "colcon",
            "build",
            "--base-paths",
            str(REPO),
            "--build-base",
            str(root / "build"),
            "--install-base",
            str(root / "install"),
        ],
        cwd=root,
        env=env,
        check=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    took = time.monotonic() - t0
    setup = root / "install" / "setup.bash"
    out = subprocess.run(
        ["bash", "-c", f"source {shlex.quote(str(setup))} && env -0"],
        env=env,
        capture_output=True,
        check=True,
    ).stdout
    sourced = dict(item.split("=", 1) for item in out.decode().split("\0") if "=" in item)
    return took, sourced, ["ros2", "run", "seal_rig", "simulator"]


def build_pip(root: Path, precompile: bool) -> tuple[float, dict[str, str], list[str]]:
    env = dict(_env(), SEAL_RIG_PRECOMPILE="1" if precompile else "0")
    target = root / "site"
    # a copy of the tree without its build/ (pip builds in the tree: an earlier build's files
    # would ship); its __pycache__ stays, as a developer's tree has it
    src = root / "src"
    shutil.copytree(
        REPO, src, ignore=shutil.ignore_patterns(".venv", "build", "runs", "*.egg-info", ".git")
    )
    t0 = time.monotonic()
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--target", target, "."],
        cwd=src,
        env=env,
        check=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    took = time.monotonic() - t0
    run_env = dict(_env(), PYTHONPATH=str(target))
    return took, run_env, [sys.executable, str(target / "bin" / "simulator")]


def first_block_s(env: dict[str, str], cmd: list[str], work: Path, timeout: float = 600) -> float:
    """Seconds from starting ``cmd`` to the first seal/tilt block heard here."""
    from std_msgs.msg import Float64MultiArray

    from seal_sim_pkg.ros.listener import Listener
    from seal_sim_pkg.ros.qos import block_qos

    lock = claim_domain()
    ros = ros_env(work, lock.domain_id)
    os.environ.update({k: ros[k] for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")})
    os.environ["FASTDDS_BUILTIN_TRANSPORTS"] = ros["FASTDDS_BUILTIN_TRANSPORTS"]
    run_env = dict(env)
    for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", "FASTDDS_BUILTIN_TRANSPORTS"):
        run_env[k] = ros[k]
    run_env["ROS_LOG_DIR"] = str(work / "ros_log")
    listener = Listener("first_start_probe")
    box = listener.subscribe(Float64MultiArray, TOPIC_TILT, block_qos(), lambda m: None)
    args = ["--ros-args", "--params-file", str(REPO / "config" / "set1_light_contact.yaml")]
    t0 = time.monotonic()
    proc = subprocess.Popen(
        [*cmd, *args],
        env=run_env,
        cwd=work,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        while not box:
            if proc.poll() is not None:
                raise RuntimeError(f"{cmd} ended with {proc.returncode}")
            if time.monotonic() - t0 > timeout:
                raise TimeoutError(f"no block from {cmd} in {timeout:g} s")
            time.sleep(0.01)
        with listener.lock:
            first = box[0][0]
        return first - t0
    finally:
        os.killpg(proc.pid, 2)
        try:
            proc.wait(20)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, 9)
            proc.wait()
        listener.close()
        lock.release()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", choices=("colcon", "pip"), help="one install mode")
    args = ap.parse_args()
    modes = [m for m in ("colcon", "pip") if args.only in (None, m)]
    if "colcon" in modes and shutil.which("ros2", path=_env()["PATH"]) is None:
        print("no ros2 command line here: the colcon rows need ros2 run", file=sys.stderr)
        modes.remove("colcon")
    print(f"load: {os.getloadavg()[0]:.1f} {os.getloadavg()[1]:.1f} {os.getloadavg()[2]:.1f}")
    rows = []
    with tempfile.TemporaryDirectory(prefix="seal_rig_first_start_") as tmp:
        for mode in modes:
            for precompile in (False, True):
                root = Path(tmp) / f"{mode}-{'pre' if precompile else 'none'}"
                root.mkdir()
                build = build_colcon if mode == "colcon" else build_pip
                build_s, env, cmd = build(root, precompile)
                cold = first_block_s(env, cmd, root)
                warm = first_block_s(env, cmd, root)
                rows.append((mode, precompile, build_s, cold, warm))
                print(
                    f"{mode:6s} {'compiled at build' if precompile else 'baseline (none)':18s} "
                    f"build {build_s:6.1f} s   first start: cold {cold:6.1f} s, warm {warm:5.1f} s",
                    flush=True,
                )
    for mode in modes:
        base = next(r for r in rows if r[0] == mode and not r[1])[3]
        for _, pre, _, cold, warm in (r for r in rows if r[0] == mode):
            print(
                f"{mode:6s} {'compiled at build' if pre else 'baseline (none)':18s} "
                f"cold/baseline-cold {cold / base:5.2f}   warm/baseline-cold {warm / base:5.2f}"
            )
    print(f"load: {os.getloadavg()[0]:.1f} {os.getloadavg()[1]:.1f} {os.getloadavg()[2]:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
