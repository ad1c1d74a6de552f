"""The ``view`` node: the rig's live view in a browser (Rerun), fed from a running rig's topics.

Subscribes to the block streams, the meters, the ground truth, the monitor's alarm and the
simulator's diagnostics (for the seal's sigma), reduces them with
:class:`~seal_sim_pkg.interface.view.ViewReducer` and sends the result every
``flush_period_s`` to a Rerun relay served on localhost, with the web viewer connected to it
(the URL is logged and printed). ``seal-rig view`` runs it; ``ros2 run seal_rig view`` too.

It never slows or blocks the rig: its subscriptions are **best effort** with short queues
(its own QoS, below), so a publisher neither waits for it nor repeats anything for it, and a
view that falls behind loses view frames (counted: ``blocks_missed``), never rig data. Only the
alarm is taken reliably (transient-local: the current state at start; 5 messages a second).

=============  ===========  ================  =====  ======================================
stream         reliability  durability        depth  why
=============  ===========  ================  =====  ======================================
block streams  best effort  volatile          100    a dropped view frame is only a view
meters                                               frame; 1 s of blocks in hand
ground truth   best effort  volatile          100    as the blocks
contact alarm  reliable     transient-local   10     the current level at start, every change
/diagnostics   best effort  volatile          10     the seal's sigma, once
=============  ===========  ================  =====  ======================================
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.msg import IntegerRange, ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray

from ..interface.blocks import BlockFormatError, unpack_block
from ..interface.contract import (
    BLOCK_KIND,
    BLOCK_TOPICS,
    METER_KIND,
    NODE_VIEW,
    SIMULATOR_HARDWARE_ID,
    TOPIC_ALARM,
    TOPIC_DIAGNOSTICS,
    TOPIC_METERS,
    TOPIC_TRUTH,
)
from ..interface.recording import (
    APPLICATION_ID,
    RerunSink,
    ViewerUnavailableError,
    rerun_module,
    serve,
)
from ..interface.view import ViewReducer
from .qos import alarm_subscriber_qos

__all__ = ["ViewNode", "main", "view_qos"]

#: the longest the spin waits before it looks at a stop request (s)
_SPIN_S = 0.2
#: queue depth of the view's best-effort subscriptions (1 s of blocks at 100 blocks/s)
VIEW_QOS_DEPTH = 100


def view_qos(depth: int = VIEW_QOS_DEPTH) -> QoSProfile:
    """The view's subscriptions: best effort, keep-last ``depth``, volatile."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.VOLATILE,
    )


def _level(msg: Any) -> int:
    level = msg.level
    return int(level if isinstance(level, int) else level[0])


#: parameter -> (default, description, low, high) (all read-only: restart the view to change)
PARAMETERS: dict[str, tuple[Any, str, float | None, float | None]] = {
    "web_port": (0, "port of the web viewer (0: 9090 if free, else a free one)", 0, 65535),
    "grpc_port": (0, "port of the Rerun relay (0: 9876 if free, else a free one)", 0, 65535),
    "open_browser": (True, "open the default browser on the viewer", None, None),
    "save": ("", "also write what is sent to this .rrd file ('' none)", None, None),
    "bins_per_second": (512.0, "min/max envelope bins per second of data and channel", 1, 1e5),
    "orbit_revolutions": (8, "revolutions in the orbit", 1, 1000),
    "spectrum_revolutions": (8, "revolutions of the order spectrum (resolution 1/R)", 1, 1000),
    "max_order": (10.0, "orders shown in the spectrum, +-", 1, 32),
    "period_s": (0.5, "data time between orbits and between spectra [s]", 1e-3, 60),
    "flush_period_s": (1.0, "wall time between sends to the viewer [s]", 0.01, 10),
}


class ViewNode(Node):
    """Live view of the rig: its streams reduced and sent to a Rerun web viewer."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_VIEW, **kwargs)
        for name, (default, description, low, high) in PARAMETERS.items():
            d = ParameterDescriptor(name=name, description=description, read_only=True)
            if isinstance(default, int) and not isinstance(default, bool) and high is not None:
                d.integer_range = [IntegerRange(from_value=int(low or 0), to_value=int(high))]
            self.declare_parameter(name, default, d)
        p = {name: self.get_parameter(name).value for name in PARAMETERS}
        for name, (_, _, low, high) in PARAMETERS.items():
            if low is not None and high is not None and not low <= float(p[name]) <= high:
                raise ValueError(
                    f"parameter '{name}' = {p[name]!r} is out of range: must be in [{low}, {high}]"
                )
        self.reducer = ViewReducer(
            bins_per_second=float(p["bins_per_second"]),
            orbit_revolutions=int(p["orbit_revolutions"]),
            spectrum_revolutions=int(p["spectrum_revolutions"]),
            max_order=float(p["max_order"]),
            period_s=float(p["period_s"]),
        )
        rr = rerun_module()
        self.recording = rr.RecordingStream(APPLICATION_ID)
        self.url, self.relay_url = serve(
            self.recording,
            grpc_port=int(p["grpc_port"]) or None,
            web_port=int(p["web_port"]) or None,
            open_browser=bool(p["open_browser"]),
            save=str(p["save"]) or None,
        )
        self.sink = RerunSink(self.recording)
        self.blocks_received = 0
        self.unusable = 0
        self.busy_s = 0.0
        self._probes_sent = False
        qos = view_qos()
        for topic in BLOCK_TOPICS:
            self.create_subscription(
                Float64MultiArray, topic, self._block_callback(BLOCK_KIND[topic]), qos
            )
        self.create_subscription(
            Float64MultiArray, TOPIC_METERS, self._block_callback(METER_KIND), qos
        )
        self.create_subscription(DiagnosticStatus, TOPIC_TRUTH, self._on_truth, qos)
        self.create_subscription(
            DiagnosticStatus, TOPIC_ALARM, self._on_alarm, alarm_subscriber_qos(10)
        )
        self.create_subscription(
            DiagnosticArray, TOPIC_DIAGNOSTICS, self._on_diagnostics, view_qos(10)
        )
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(float(p["flush_period_s"]), self._flush, clock=steady)
        self.create_timer(10.0, self._report, clock=steady)
        self._t_start = time.monotonic()
        self._cpu_start = time.process_time()
        self.get_logger().info(f"live view: {self.url} (relay {self.relay_url})")
        print(f"seal-rig view: open {self.url}", flush=True)

    # ------------------------------------------------------------------ input
    def _block_callback(self, stream: str) -> Any:
        def cb(msg: Float64MultiArray) -> None:
            t0 = time.perf_counter()
            self.blocks_received += 1
            try:
                channels, rows = unpack_block(msg)
            except BlockFormatError:
                self.unusable += 1
                return
            self.reducer.add_block(stream, channels, rows)
            if stream == "film" and not self._probes_sent:
                self._probes_sent = True
                self._send_layout(sum(c.startswith("probe_") for c in channels))
            self.busy_s += time.perf_counter() - t0

        return cb

    def _send_layout(self, probes: int) -> None:
        from ..interface.recording import blueprint

        self.recording.send_blueprint(blueprint(probes), make_active=True, make_default=True)

    def _on_truth(self, msg: DiagnosticStatus) -> None:
        self.reducer.add_truth({kv.key: kv.value for kv in msg.values})

    def _on_alarm(self, msg: DiagnosticStatus) -> None:
        self.reducer.add_alarm(_level(msg), msg.message, {kv.key: kv.value for kv in msg.values})

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        if self.reducer.surface_sigma is not None:
            return
        for st in msg.status:
            if st.hardware_id == SIMULATOR_HARDWARE_ID:
                self.reducer.add_seal({kv.key: kv.value for kv in st.values})

    # ------------------------------------------------------------------ output
    def _flush(self) -> None:
        t0 = time.perf_counter()
        batch = self.reducer.take()
        if not batch.empty():
            self.sink.send(batch)
        self.busy_s += time.perf_counter() - t0

    def status(self) -> dict[str, Any]:
        """Counts and cost so far: blocks, view frames missed, points sent, CPU fraction."""
        wall = max(time.monotonic() - self._t_start, 1e-9)
        return {
            "data_time_s": self.reducer.t,
            "blocks_received": self.blocks_received,
            "blocks_missed": self.reducer.blocks_missed,
            "unusable": self.unusable,
            "points_sent": self.sink.points_sent,
            "cpu_fraction": (time.process_time() - self._cpu_start) / wall,
        }

    def _report(self) -> None:
        s = self.status()
        if not s["blocks_received"]:
            self.get_logger().info("live view: no rig data yet (is the rig on this domain?)")
            return
        self.get_logger().info(
            f"live view: data time {s['data_time_s']:.2f} s, {s['blocks_received']} blocks "
            f"({s['blocks_missed']} view frames missed), {s['points_sent']} points sent, "
            f"CPU {100 * s['cpu_fraction']:.1f} % of a core"
        )

    def close(self) -> None:
        """Send what is left and close the recording (its .rrd file, when saving)."""
        batch = self.reducer.take(final=True)
        if not batch.empty():
            self.sink.send(batch)
        self.recording.flush()
        s = self.status()
        print(
            f"seal-rig view: data time {s['data_time_s']:.2f} s, {s['blocks_received']} blocks "
            f"received, {s['blocks_missed']} view frames missed, {s['points_sent']} points sent, "
            f"CPU {100 * s['cpu_fraction']:.1f} % of a core",
            flush=True,
        )


def run_view(factory: Callable[[], ViewNode], args: list[str] | None = None) -> int:
    """Init rclpy, build the view node, spin it until Ctrl-C / SIGTERM; the exit code.

    The node spins on rclpy's events executor: measured here (bench/bench_view.py, the rig's
    five block and truth streams at x1) it takes a third of the CPU of the default
    single-threaded executor to receive the same messages (124 against 385 us a message), the
    difference between a view within its 20 % of a core and one beyond it. A bad parameter is
    reported as ``view: error: <message>`` before anything runs (exit code 2).

    SIGINT and SIGTERM are this function's own (rclpy's handlers shut the context down without
    waking the events executor): they end the spin within ``_SPIN_S``, then the node sends
    what it holds and closes its recording.
    """
    import signal
    import threading

    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.experimental import EventsExecutor
    from rclpy.signals import SignalHandlerOptions

    try:
        rclpy.init(
            args=args if args is not None else sys.argv,
            signal_handler_options=SignalHandlerOptions.NO,
        )
    except Exception as exc:  # rcl refuses the command line
        print(f"{NODE_VIEW}: error: bad command line (--ros-args): {exc}", file=sys.stderr)
        return 2
    stop = threading.Event()
    old = {s: signal.signal(s, lambda *_: stop.set()) for s in (signal.SIGINT, signal.SIGTERM)}
    node = None
    executor = None
    try:
        node = factory()
        executor = EventsExecutor()
        executor.add_node(node)
        while not stop.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=_SPIN_S)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, ViewerUnavailableError) as exc:
        print(f"{NODE_VIEW}: error: {exc}", file=sys.stderr)
        return 2
    finally:
        if executor is not None:
            executor.shutdown()
        if node is not None:
            node.close()
            node.destroy_node()
        rclpy.try_shutdown()
        for s, handler in old.items():
            signal.signal(s, handler)
    return 0


def main(args: list[str] | None = None) -> int:
    """Run the view node until Ctrl-C / SIGTERM; returns the exit code (2 on bad parameters)."""
    return run_view(ViewNode, args)


if __name__ == "__main__":
    sys.exit(main())
