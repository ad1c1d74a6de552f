"""The layout keeps its promises: layers import only downwards, the cores never import ROS, no
import cycles, the stream contract is spelled in one module, the public API imports without ROS."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import REPO

pytestmark = pytest.mark.unit

PACKAGES = ("seal_sim_pkg", "seal_monitor_pkg")

#: layer -> the layers of this project it may import (docs/architecture.md)
ALLOWED = {
    "seal_sim_pkg.interface": set(),
    "seal_sim_pkg.core": {"seal_sim_pkg.interface"},
    "seal_monitor_pkg.core": {"seal_sim_pkg.interface", "seal_sim_pkg.core"},
    "seal_sim_pkg.ros": {"seal_sim_pkg.interface", "seal_sim_pkg.core"},
    "seal_monitor_pkg.ros": {"seal_sim_pkg.interface", "seal_monitor_pkg.core", "seal_sim_pkg.ros"},
    "seal_sim_pkg.app": {
        "seal_sim_pkg.interface",
        "seal_sim_pkg.core",
        "seal_sim_pkg.ros",
        "seal_monitor_pkg.core",
    },
    "seal_sim_pkg.testing": {
        "seal_sim_pkg.interface",
        "seal_sim_pkg.core",
        "seal_sim_pkg.ros",
        "seal_sim_pkg.app",
        "seal_monitor_pkg.core",
    },
    # the package roots hold the public API only
    "seal_sim_pkg": {"seal_sim_pkg.interface", "seal_sim_pkg.core"},
    "seal_monitor_pkg": {"seal_monitor_pkg.core"},
}
ROS_MODULES = {
    "rclpy",
    "std_msgs",
    "std_srvs",
    "diagnostic_msgs",
    "rcl_interfaces",
    "builtin_interfaces",
    "rosgraph_msgs",
    "launch",
    "launch_ros",
    "ament_index_python",
}
#: third-party modules a layer must not import (beyond ROS for the ROS-free layers)
FORBIDDEN = {
    "seal_sim_pkg.interface": ROS_MODULES | {"scipy", "numba", "matplotlib"},
    "seal_sim_pkg.core": ROS_MODULES | {"matplotlib", "rosbags"},
    "seal_monitor_pkg.core": ROS_MODULES | {"numba"},
    "seal_sim_pkg": ROS_MODULES,
    "seal_monitor_pkg": ROS_MODULES,
}


def _modules() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for path in sorted((REPO / pkg).rglob("*.py")):
            rel = path.relative_to(REPO).with_suffix("")
            parts = list(rel.parts)
            if parts[-1] == "__init__":
                parts.pop()
            out[".".join(parts)] = path
    return out


MODULES = _modules()


def _layer(module: str) -> str:
    parts = module.split(".")
    return ".".join(parts[:2]) if len(parts) > 1 and ".".join(parts[:2]) in ALLOWED else parts[0]


def _imports(module: str, path: Path) -> set[str]:
    """Every module this one imports (top-level and function-local), absolute names."""
    tree = ast.parse(path.read_text())
    is_pkg = path.name == "__init__.py"
    base = module.split(".") if is_pkg else module.split(".")[:-1]
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                anchor = base[: len(base) - (node.level - 1)]
                name = ".".join([*anchor, node.module] if node.module else anchor)
            else:
                name = node.module or ""
            out.add(name)
            # "from . import kernels" imports a module
            for alias in node.names:
                if f"{name}.{alias.name}" in MODULES:
                    out.add(f"{name}.{alias.name}")
    return out


def _internal(name: str) -> str | None:
    """The project module an import names (its longest known prefix), None for third-party."""
    parts = name.split(".")
    while parts:
        cand = ".".join(parts)
        if cand in MODULES:
            return cand
        parts.pop()
    return None


GRAPH = {
    m: {t for t in (_internal(i) for i in _imports(m, p)) if t and t != m}
    for m, p in MODULES.items()
}


def test_the_layers_cover_every_module():
    for m in MODULES:
        assert _layer(m) in ALLOWED, m


@pytest.mark.parametrize("module", sorted(MODULES))
def test_a_module_imports_only_the_layers_below_its_own(module):
    layer = _layer(module)
    for target in GRAPH[module]:
        t_layer = _layer(target)
        if t_layer == layer:
            continue
        assert t_layer in ALLOWED[layer], f"{module} ({layer}) imports {target} ({t_layer})"
    third_party = {
        i.split(".")[0] for i in _imports(module, MODULES[module]) if _internal(i) is None
    }
    bad = third_party & FORBIDDEN.get(layer, set())
    assert not bad, f"{module} ({layer}) imports {sorted(bad)}"


def test_there_are_no_import_cycles():
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m: str) -> None:
        state[m] = 1
        stack.append(m)
        for t in sorted(GRAPH[m]):
            if state.get(t) == 1:
                cycle = [*stack[stack.index(t) :], t]
                raise AssertionError("import cycle: " + " -> ".join(cycle))
            if t not in state:
                visit(t)
        stack.pop()
        state[m] = 2

    for m in sorted(MODULES):
        if m not in state:
            visit(m)


def _string_constants(path: Path) -> list[tuple[int, str]]:
    """String literals of a module, docstrings excluded (f-string pieces included)."""
    tree = ast.parse(path.read_text())
    docstrings = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                docstrings.add(id(body[0].value))
    return [
        (n.lineno, n.value)
        for n in ast.walk(tree)
        if isinstance(n, ast.Constant) and isinstance(n.value, str) and id(n) not in docstrings
    ]


def test_the_stream_contract_is_spelled_in_one_module_only():
    from seal_sim_pkg.interface import contract

    names = {
        v
        for k, v in vars(contract).items()
        if k.startswith(("TOPIC_", "SERVICE_")) and isinstance(v, str)
    }
    names |= {"seal_rig_simulator"}
    contract_path = REPO / "seal_sim_pkg" / "interface" / "contract.py"
    files = [
        *MODULES.values(),
        *sorted((REPO / "bench").glob("*.py")),
        *sorted((REPO / "launch").glob("*.py")),
    ]
    found = []
    for path in files:
        if path == contract_path:
            continue
        for line, text in _string_constants(path):
            hits = [n for n in names if n in text]
            if hits:
                found.append(f"{path.relative_to(REPO)}:{line}: {text!r}")
    assert not found, "stream contract names outside interface/contract.py:\n" + "\n".join(found)


def _python(code: str, timeout: float) -> subprocess.CompletedProcess[str]:
    """``code`` run by a new interpreter in the repository; it must exit 0."""
    r = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=timeout, cwd=REPO
    )
    assert r.returncode == 0, r.stderr
    return r


@pytest.mark.slow  # a fresh interpreter imports and runs the stack
def test_the_public_api_imports_without_ros():
    code = (
        "import sys\n"
        f"for m in {sorted(ROS_MODULES)!r}: sys.modules[m] = None\n"
        "from seal_sim_pkg import SealParameters, Simulation, summarize\n"
        "from seal_monitor_pkg import SealAnalyser, MonitorSettings\n"
        "import seal_sim_pkg.core.kernels, seal_monitor_pkg.core.offline, "
        "seal_monitor_pkg.core.report\n"
        "import seal_sim_pkg.interface.contract, seal_sim_pkg.interface.blocks\n"
        "p = SealParameters(tau_end=3.0)\n"
        "s = Simulation(p).run()\n"
        "print(len(s) > 0, SealAnalyser(MonitorSettings()).status().level)\n"
    )
    r = _python(code, timeout=300)
    assert r.stdout.split() == ["True", "3"]


def test_importing_the_monitor_does_not_load_the_physics_kernels():
    code = (
        "import sys, seal_monitor_pkg, seal_sim_pkg.interface.contract; "
        "print('numba' in sys.modules)"
    )
    r = _python(code, timeout=120)
    assert r.stdout.strip() == "False"


def test_the_figure_workers_of_simulate_carry_neither_numba_nor_the_kernels():
    """`seal-rig simulate` forks its figure workers before it imports numba and the kernels.

    The command line and the figures' drawing import neither, so the workers import matplotlib
    while the parent imports numba (on the other core) and none of them carries the kernels.
    """
    code = (
        "import sys, seal_sim_pkg.app.cli\n"
        "print('numba' in sys.modules, 'matplotlib' in sys.modules)\n"
        "from seal_sim_pkg.app import plots\n"
        "print('numba' in sys.modules, 'seal_sim_pkg.core.kernels' in sys.modules)\n"
    )
    r = _python(code, timeout=120)
    assert r.stdout.split() == ["False", "False", "False", "False"]


#: the modules that import rerun (the viewer is optional): inside functions only, so that the rig,
#: the reports and the public API import without it
RERUN_MODULES = {"seal_sim_pkg.interface.recording"}


def _top_level_imports(path: Path) -> set[str]:
    out: set[str] = set()
    for node in ast.parse(path.read_text()).body:
        if isinstance(node, ast.Import):
            out.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
            out.add(node.module.split(".")[0])
    return out


@pytest.mark.parametrize("module", sorted(MODULES))
def test_rerun_is_imported_by_the_view_only_and_only_when_used(module):
    third_party = {
        i.split(".")[0] for i in _imports(module, MODULES[module]) if _internal(i) is None
    }
    if "rerun" in third_party:
        assert module in RERUN_MODULES, f"{module} imports rerun (only {sorted(RERUN_MODULES)})"
    assert "rerun" not in _top_level_imports(MODULES[module]), f"{module}: rerun at import time"


@pytest.mark.slow  # a fresh interpreter imports and runs the stack
def test_the_rig_and_its_reports_import_and_run_without_the_viewer(tmp_path):
    code = (
        "import sys\n"
        "sys.modules['rerun'] = None\n"
        "import seal_sim_pkg.ros.simulator_node, seal_sim_pkg.ros.view_node\n"
        "import seal_sim_pkg.app.cli, seal_monitor_pkg.core.offline\n"
        "from seal_sim_pkg.interface.recording import ViewerUnavailableError, rerun_module,"
        " write_recording\n"
        f"print(write_recording('no-bag', {str(tmp_path)!r}))\n"
        "try:\n"
        "    rerun_module()\n"
        "except ViewerUnavailableError as exc:\n"
        "    print('unavailable:', exc)\n"
    )
    r = _python(code, timeout=300)
    lines = r.stdout.splitlines()
    assert lines[0] == "None"  # no recording.rrd, and no error: the report goes on
    assert "pip install" in lines[1] and "rerun-sdk" in lines[1]
    assert not (tmp_path / "recording.rrd").exists()


# ---------------------------------------------------------------------- the size limits
#: what one can hold in one's head (docs/architecture.md, "Size limits")
MAX_CLASS_LINES = 400
MAX_FUNCTION_LINES = 120
MAX_ARGUMENTS = 12
#: the numba hot loops, long on purpose (one compiled loop, no calls in its inner steps): the
#: only functions allowed over MAX_FUNCTION_LINES. Their arguments are bundled all the same
LONG_FUNCTIONS = {
    ("seal_sim_pkg/core/kernels.py", "loads"),
    ("seal_sim_pkg/core/kernels.py", "advance"),
}


def _too_big(path: Path) -> list[str]:
    where_file = path.relative_to(REPO).as_posix()
    big = []
    for node in ast.walk(ast.parse(path.read_text())):
        if not isinstance(node, ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef):
            continue
        span = (node.end_lineno or node.lineno) - node.lineno + 1
        where = f"{where_file}:{node.lineno} {node.name}"
        if isinstance(node, ast.ClassDef):
            if span > MAX_CLASS_LINES:
                big.append(f"class {where}: {span} lines (at most {MAX_CLASS_LINES})")
            continue
        args = node.args
        n = len(args.posonlyargs) + len(args.args) + len(args.kwonlyargs)
        n -= bool(args.args and args.args[0].arg in ("self", "cls"))
        if span > MAX_FUNCTION_LINES and (where_file, node.name) not in LONG_FUNCTIONS:
            big.append(f"function {where}: {span} lines (at most {MAX_FUNCTION_LINES})")
        if n > MAX_ARGUMENTS:
            big.append(f"function {where}: {n} arguments (at most {MAX_ARGUMENTS})")
    return big


def test_no_class_over_400_lines_no_function_over_120_no_signature_over_12():
    big = [msg for path in sorted(MODULES.values()) for msg in _too_big(path)]
    assert not big, "\n".join(big)


def test_the_size_limits_see_what_they_should():
    long_ones = {
        (f, name)
        for f, name in LONG_FUNCTIONS
        if any(
            isinstance(node, ast.FunctionDef) and node.name == name
            for node in ast.walk(ast.parse((REPO / f).read_text()))
        )
    }
    assert long_ones == LONG_FUNCTIONS  # the allow-list names functions that exist
    assert {p.relative_to(REPO).parts[0] for p in MODULES.values()} == set(PACKAGES)
    assert len(MODULES) > 70  # every module of both packages, not the cores only
    sample = REPO / "tests" / "test_architecture.py"  # this file: no class, functions are short
    assert _too_big(sample) == []


#: tables that are not stream blocks (a benchmark's own results, column by column)
NOT_BLOCKS = {"bench/thermal_startup.py"}


def _is_time_column(node: ast.expr) -> bool:
    """``t``, ``tt``, ``s.t``, ``t[...]``: a block's leading time column."""
    if isinstance(node, ast.Subscript):
        node = node.value
    if isinstance(node, ast.Name):
        return node.id in ("t", "tt")
    return isinstance(node, ast.Attribute) and node.attr == "t"


def test_no_block_layout_is_framed_by_hand_in_tests_or_benchmarks():
    """Blocks are made by core.rig (frame_series of a run, block_rows by channel name).

    A ``np.column_stack((t, ...))`` spells a layout by position, which the contract does not
    guard: a column order changed in the contract would pass unnoticed.
    """
    framed = []
    files = sorted((REPO / "tests").rglob("*.py")) + sorted((REPO / "bench").rglob("*.py"))
    for path in files:
        rel = path.relative_to(REPO).as_posix()
        if rel in NOT_BLOCKS:
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if (
                isinstance(node, ast.Call)
                and isinstance(node.func, ast.Attribute)
                and node.func.attr in ("column_stack", "hstack", "stack")
                and node.args
                and isinstance(node.args[0], ast.Tuple | ast.List)
                and node.args[0].elts
                and _is_time_column(node.args[0].elts[0])
            ):
                framed.append(f"{rel}:{node.lineno}")
    assert not framed, "blocks framed by hand (use core.rig.block_rows): " + ", ".join(framed)
