"""``seal-rig view``: the rig's live view in the browser (Rerun), from a running rig or a bag.

* live: the ``view`` node (:mod:`seal_sim_pkg.ros.view_node`) on the rig's ROS domain and
  namespace, serving the viewer on localhost until Ctrl-C;
* ``--bag DIR``: the bag's streams played into the served viewer at ``--rate`` (no ROS), the
  viewer kept up afterwards until Ctrl-C.

docs/viewing.md is the user's guide.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from pathlib import Path
from typing import Any

from ..interface.paramspec import ParameterError

# the view's modules load with the command (seal-rig's other commands start without them)

__all__ = ["view_bag", "view_live"]


def view_live(
    domain: int | None,
    namespace: str | None,
    web_port: int | None,
    grpc_port: int | None,
    open_browser: bool,
    save: str | None = None,
) -> int:
    """Run the view node on ``domain`` (default: this environment's ROS_DOMAIN_ID) until Ctrl-C.

    With ``domain`` given, discovery is localhost-only, as ``seal-rig run --domain`` runs the
    rig. Returns the node's exit code.
    """
    from ..interface.recording import rerun_module

    rerun_module()  # say at once when the viewer is not installed
    if domain is not None:
        if not 0 <= domain <= 232:
            raise ParameterError(f"--domain = {domain} is out of range: must be in [0, 232]")
        os.environ["ROS_DOMAIN_ID"] = str(domain)
        os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    from rclpy.parameter import Parameter

    from ..ros.view_node import ViewNode, run_view

    overrides = [
        Parameter("web_port", value=int(web_port or 0)),
        Parameter("grpc_port", value=int(grpc_port or 0)),
        Parameter("open_browser", value=bool(open_browser)),
        Parameter("save", value=str(save or "")),
    ]
    ns = (namespace or "").strip()
    if ns and not ns.startswith("/"):
        ns = "/" + ns

    def factory() -> Any:
        return ViewNode(parameter_overrides=overrides, **({"namespace": ns} if ns else {}))

    return run_view(factory, ["seal-rig-view"])


def view_bag(
    bag: str | Path,
    rate: float,
    web_port: int | None,
    grpc_port: int | None,
    open_browser: bool,
    save: str | None = None,
    hold: bool = True,
    until_s: float | None = None,
) -> int:
    """Play ``bag`` into a served viewer at ``rate``; keep serving until Ctrl-C when ``hold``."""
    from ..interface.bags import open_bag
    from ..interface.recording import APPLICATION_ID, RerunSink, play_bag, rerun_module, serve
    from ..interface.view import ViewReducer

    rr = rerun_module()
    path = Path(bag)
    if not (path / "metadata.yaml").is_file():
        raise ParameterError(f"--bag '{bag}' is not a bag folder (no metadata.yaml)")
    with open_bag(path) as rig_bag:  # a bag that cannot be read is refused before serving
        damage = rig_bag.damage_report()
    if damage:
        print(f"seal-rig view: damaged splits left out: {damage}", file=sys.stderr)
    stop = threading.Event()

    def on_signal(signum: int, frame: Any) -> None:
        stop.set()

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    rec = rr.RecordingStream(APPLICATION_ID)
    try:
        url, _ = serve(rec, grpc_port, web_port, open_browser, save)
        print(f"seal-rig view: open {url}", flush=True)
        sink = RerunSink(rec)
        counts = play_bag(path, ViewReducer(), sink.send, rate=rate, stop=stop, until_s=until_s)
        rec.flush()
        print(
            f"seal-rig view: played {counts['messages']} messages of {path} "
            f"({counts['unusable']} unusable), {sink.points_sent} points"
            + ("; serving until Ctrl-C" if hold and not stop.is_set() else ""),
            flush=True,
        )
        while hold and not stop.wait(0.2):
            pass
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)
        rec.flush()
        rec.disconnect()
    return 0


def _cmd_view(args: Any) -> int:
    from ..interface.recording import ViewerUnavailableError

    if args.bag is None and (args.rate is not None or args.until is not None):
        raise ParameterError(
            "--rate and --until apply to --bag only (a live view runs at the rig's pace)"
        )
    try:
        if args.bag is not None:
            if args.domain is not None or args.namespace is not None:
                raise ParameterError("--bag plays a bag without ROS: no --domain or --namespace")
            rate = 1.0 if args.rate is None else float(args.rate)
            if not (0.0 <= rate <= 1000.0):
                raise ParameterError(
                    f"--rate = {rate!r} is out of range: must be in [0, 1000] (0: fastest)"
                )
            return view_bag(
                args.bag,
                rate,
                args.web_port,
                args.grpc_port,
                not args.no_browser,
                args.save,
                until_s=args.until,
            )
        return view_live(
            args.domain,
            args.namespace,
            args.web_port,
            args.grpc_port,
            not args.no_browser,
            args.save,
        )
    except ViewerUnavailableError as exc:
        print(f"seal-rig view: error: {exc}", file=sys.stderr)
        return 2
    except ValueError as exc:  # a port in use or out of range
        if isinstance(exc, ParameterError):
            raise
        raise ParameterError(str(exc)) from exc


def add_view_command(sub: Any) -> None:
    """The ``seal-rig view`` subcommand (argparse subparsers ``sub``)."""
    vp = sub.add_parser(
        "view",
        help="live view of a running rig (or a bag) in the browser: Rerun, served on localhost",
    )
    vp.add_argument(
        "--domain",
        type=int,
        default=None,
        help="ROS_DOMAIN_ID of the rig (e.g. seal-rig run --domain N; default: this shell's)",
    )
    vp.add_argument("--namespace", default=None, help="the rig's namespace (default: none)")
    vp.add_argument("--bag", default=None, help="play this bag into the viewer instead (no ROS)")
    vp.add_argument(
        "--rate", type=float, default=None, help="--bag: playback speed (default 1; 0: fastest)"
    )
    vp.add_argument(
        "--until",
        type=float,
        default=None,
        metavar="SECONDS",
        help="--bag: stop playing at this data time (the view as it was then)",
    )
    vp.add_argument(
        "--web-port", type=int, default=None, help="web viewer port (default 9090 if free)"
    )
    vp.add_argument(
        "--grpc-port", type=int, default=None, help="Rerun relay port (default 9876 if free)"
    )
    vp.add_argument("--no-browser", action="store_true", help="print the URL, open no browser")
    vp.add_argument("--save", default=None, help="also write what is sent to this .rrd file")
    vp.set_defaults(func=_cmd_view)
