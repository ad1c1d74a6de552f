"""Maps of a sweep: heat maps of any record figure, the regime map, the linear theory over it.

``seal-rig sweep plot DIR --x shaft_speed --y rotor_runout [--z FIGURE]`` and
``seal-rig chart SPEC`` (docs/sweeps.md). matplotlib's object API (``Figure``), no pyplot.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.cm import ScalarMappable
from matplotlib.colors import BoundaryNorm, ListedColormap
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from ..core import linear
from ..core.analysis import REGIMES
from ..core.params import SealParameters
from ..interface.files import load_yaml
from ..interface.paramspec import ParameterError
from .pages import write_sweep_index
from .sweep import SpecError, read_records

__all__ = [
    "DEFAULT_FIGURES",
    "REGIME_COLOURS",
    "THICK_FILM_H_OVER_C0",
    "linear_comparison",
    "plot_chart",
    "plot_sweep",
]

#: A case's film counts as thick (the linear theory's domain) when its h_min stays above this
#: fraction of C0 over the steady window: r_o gamma* is then small against the gap.
THICK_FILM_H_OVER_C0 = 0.7
#: relative difference beyond which the linear theory and a run part ways
AGREEMENT_TOLERANCE = 0.10

#: heat maps drawn when no --z is given
DEFAULT_FIGURES = (
    "h_min_over_sigma_min",
    "h_min_over_C0.min",
    "contact_force_max_N",
    "relative_tilt_rad.max",
    "poincare.return_error_rel",
)
REGIME_COLOURS = {
    "no_contact": "#4daf4a",
    "light_contact": "#ffd92f",
    "heavy_contact": "#ff7f00",
    "film_lost": "#e41a1c",
    "failed": "#999999",
}
_LABELS = {
    "shaft_speed": "shaft speed n (rad/s)",
    "rotor_runout": "rotor run-out gamma_r (rad)",
    "static_misalignment": "static misalignment gamma_st (rad)",
    "coning": "coning beta (rad)",
    "surface_sigma": "surface sigma (m)",
}


def _label(name: str) -> str:
    return _LABELS.get(name, name)


def _float_column(table: Any, name: str) -> np.ndarray:
    if name not in table.column_names:
        cols = [c for c in table.column_names if not c.startswith("poincare.points")]
        raise SpecError(f"no column {name!r} in the records; columns: {', '.join(cols)}")
    vals = table.column(name).to_pylist()
    out = np.full(len(vals), np.nan)
    for i, v in enumerate(vals):
        if isinstance(v, bool) or (isinstance(v, (int, float)) and v is not None):
            out[i] = float(v)
        elif isinstance(v, str):
            out[i] = {"inner": 0.0, "outer": 1.0}.get(v, np.nan)
    return out


class _Grid:
    """Records laid on the (x, y) grid when they form one, else scattered points."""

    def __init__(self, x: np.ndarray, y: np.ndarray) -> None:
        self.x, self.y = x, y
        self.xs = np.unique(x)
        self.ys = np.unique(y)
        self.ix = np.searchsorted(self.xs, x)
        self.iy = np.searchsorted(self.ys, y)
        cells = set(zip(self.ix.tolist(), self.iy.tolist(), strict=True))
        self.is_grid = len(cells) == len(x) and len(self.xs) > 1 and len(self.ys) > 1

    def values(self, z: np.ndarray) -> np.ndarray:
        out = np.full((len(self.ys), len(self.xs)), np.nan)
        out[self.iy, self.ix] = z
        return out

    @staticmethod
    def edges(v: np.ndarray) -> np.ndarray:
        mid = 0.5 * (v[1:] + v[:-1])
        return np.concatenate([[v[0] - (mid[0] - v[0])], mid, [v[-1] + (v[-1] - mid[-1])]])


def _select(table: Any, x: str, y: str, where: Mapping[str, float]) -> Any:
    """The records with the ``where`` values (the nearest recorded value of each)."""
    keep = np.ones(table.num_rows, dtype=bool)
    for name, value in where.items():
        col = _float_column(table, name)
        nearest = col[np.nanargmin(np.abs(col - value))]
        keep &= np.isclose(col, nearest, rtol=1e-9, atol=0.0)
    table = table.filter(keep)
    # any other parameter that varies makes the map ambiguous
    from ..core.params import PARAMETER_SPECS

    others = []
    for name in PARAMETER_SPECS:
        if name in (x, y) or name not in table.column_names:
            continue
        vals = {repr(v) for v in table.column(name).to_pylist()}
        if len(vals) > 1:
            others.append(name)
    if others:
        raise SpecError(
            f"parameters besides {x} and {y} vary in these records: {', '.join(others)}; "
            "choose a slice with --where NAME=VALUE"
        )
    return table


def _varied(table: Any, first: Sequence[str]) -> list[str]:
    """The parameters that differ between records (``first`` first): what tells cases apart."""
    from ..core.params import PARAMETER_SPECS

    out = [n for n in first if n in table.column_names]
    for name in PARAMETER_SPECS:
        if (
            name not in out
            and name in table.column_names
            and len({repr(v) for v in table.column(name).to_pylist()}) > 1
        ):
            out.append(name)
    return out


def _regime_codes(table: Any) -> np.ndarray:
    names = table.column("regime").to_pylist()
    return np.array([REGIMES.index(r) if r in REGIMES else REGIMES.index("failed") for r in names])


def _boundaries(ax: Any, grid: _Grid, codes: np.ndarray) -> None:
    """Cell edges between different regimes (thick black where contact begins)."""
    c = grid.values(codes.astype(float))
    xe, ye = _Grid.edges(grid.xs), _Grid.edges(grid.ys)
    nc = REGIMES.index("no_contact")
    for j in range(c.shape[0]):
        for i in range(c.shape[1]):
            if i + 1 < c.shape[1] and c[j, i] != c[j, i + 1]:
                contact = nc in (c[j, i], c[j, i + 1])
                ax.plot(
                    [xe[i + 1]] * 2,
                    [ye[j], ye[j + 1]],
                    color="black",
                    lw=2.5 if contact else 1.0,
                )
            if j + 1 < c.shape[0] and c[j, i] != c[j + 1, i]:
                contact = nc in (c[j, i], c[j + 1, i])
                ax.plot(
                    [xe[i], xe[i + 1]],
                    [ye[j + 1]] * 2,
                    color="black",
                    lw=2.5 if contact else 1.0,
                )


def _linear_overlay(
    ax: Any, base: SealParameters, x: str, y: str, xs: np.ndarray, ys: np.ndarray
) -> dict[str, Any]:
    """Linear theory over a (shaft_speed, y) map: stability threshold and contact onset."""
    if x != "shaft_speed":
        return {}
    speeds = np.linspace(float(xs.min()), float(xs.max()), 81)
    info: dict[str, Any] = {}
    if y == "rotor_runout":
        runouts = np.linspace(float(ys.min()), float(ys.max()), 41)
        ch = linear.chart(base, speeds, runouts)
        for n in ch.thresholds:
            ax.axvline(n, color="navy", lw=2, ls="--")
        ok = np.isfinite(ch.contact_runout) & (ch.contact_runout > 0)
        ax.plot(
            speeds[ok],
            ch.contact_runout[ok],
            color="navy",
            lw=2,
            ls=":",
            label=f"linear theory: h_min = {linear.CONTACT_ONSET_H_OVER_SIGMA:g} sigma",
        )
        info = {
            "thresholds_rad_s": ch.thresholds,
            "growth_rate_per_s": [float(ch.growth_rate.min()), float(ch.growth_rate.max())],
            "whirl_ratio": [float(ch.whirl_ratio.min()), float(ch.whirl_ratio.max())],
            "contact_runout_rad": [
                None if not math.isfinite(v) else float(v) for v in ch.contact_runout
            ],
            "speeds_rad_s": speeds.tolist(),
        }
        growth = ch.growth_rate
    else:
        ths = []
        for v in ys:
            p = base.replace(**{y: float(v)})
            ths.append(linear.stability_threshold(p, speeds))
        ty = [(t, float(v)) for v, tt in zip(ys, ths, strict=True) for t in tt]
        if ty:
            ax.plot([t for t, _ in ty], [v for _, v in ty], color="navy", lw=2, ls="--")
        info = {"thresholds_rad_s": {repr(float(v)): t for v, t in zip(ys, ths, strict=True)}}
        growth = np.array([linear.linearise(base, float(n)).growth_rate for n in speeds])
    if not info.get("thresholds_rad_s"):
        state = "unstable" if np.all(growth > 0) else "stable" if np.all(growth < 0) else "mixed"
        info["linear_stability"] = state
        ax.text(
            0.02,
            0.98,
            f"linear theory: {state} over the whole map"
            + (
                f" (growth {growth.min():.3g}-{growth.max():.3g} 1/s)"
                if state == "unstable"
                else ""
            ),
            transform=ax.transAxes,
            va="top",
            fontsize=8,
            color="navy",
            bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "none"},
        )
    return info


def _base_of(out_dir: Path) -> SealParameters | None:
    spec = out_dir / "sweep.yaml"
    if not spec.is_file():
        return None
    doc = load_yaml(spec, "sweep record")  # ROS numbers, unique keys, a clear error if damaged
    if not isinstance(doc, dict):
        raise ParameterError(f"sweep record '{spec}' holds a {type(doc).__name__}, not a mapping")
    values = dict(doc.get("base_values", {}))
    values.update(doc.get("set") or {})
    for k in ("tau_end", "fidelity"):
        if k in doc:
            values[k] = doc[k]
    return SealParameters.from_mapping(values)


def linear_comparison(table: Any) -> dict[str, Any]:
    """The linear theory beside every record: predicted relative tilt and where they part ways.

    For each case: the linear forced response of its parameters (synchronous and largest
    relative tilt), the nonlinear run's, their ratio, and why they differ when they do
    (linearly unstable: a self-excited whirl; contact; thin film; film lost). Returns per-case
    arrays and the agreement over the thick-film, linearly stable, contact-free cases.
    """
    from ..core.params import PARAMETER_SPECS

    names = [n for n in PARAMETER_SPECS if n in table.column_names]
    params = table.select(names).to_pylist()
    lin_sync, lin_max, stable = [], [], []
    linearisers: dict[str, Any] = {}
    for values in params:
        p = SealParameters.from_mapping(values)
        key = repr({k: v for k, v in values.items() if k not in ("shaft_speed", "rotor_runout")})
        lin = linearisers.get(key)
        if lin is None:
            lin = linearisers[key] = linear.Linearizer(p)
        lm = lin.model(p.shaft_speed)
        r = lin.response(lm, p.rotor_runout)
        lin_sync.append(r.synchronous)
        lin_max.append(r.relative_tilt_max)
        stable.append(lm.stable)
    nl_sync = _float_column(table, "relative_tilt_rad.synchronous")
    nl_max = _float_column(table, "relative_tilt_rad.max")
    h_min = _float_column(table, "h_min_over_C0.min")
    regimes = table.column("regime").to_pylist()
    ls, lx = np.array(lin_sync), np.array(lin_max)
    err_sync = ls / nl_sync - 1.0
    err_max = lx / nl_max - 1.0
    why = []
    for i, reg in enumerate(regimes):
        if reg in ("failed", "film_lost", "heavy_contact"):
            why.append(reg)
        elif not stable[i]:
            why.append("linearly_unstable")
        elif reg != "no_contact":
            why.append("contact")
        elif not h_min[i] > THICK_FILM_H_OVER_C0:
            why.append("thin_film")
        else:
            why.append("thick_film")
    thick = np.array([w == "thick_film" for w in why])
    agree = (
        thick & (np.abs(err_sync) <= AGREEMENT_TOLERANCE) & (np.abs(err_max) <= AGREEMENT_TOLERANCE)
    )

    def stats(e: np.ndarray) -> dict[str, float] | None:
        e = np.abs(e[thick & np.isfinite(e)])
        if not e.size:
            return None
        return {"median_pct": 100 * float(np.median(e)), "max_pct": 100 * float(e.max())}

    return {
        "linear_synchronous_rad": ls,
        "linear_relative_tilt_max_rad": lx,
        "ratio_max": nl_max / lx,
        "linearly_stable": np.array(stable),
        "class": why,
        "summary": {
            "thick_film_h_over_C0": THICK_FILM_H_OVER_C0,
            "tolerance_pct": 100 * AGREEMENT_TOLERANCE,
            "cases": len(why),
            "by_class": {c: why.count(c) for c in sorted(set(why))},
            "thick_film_cases": int(thick.sum()),
            "thick_film_within_tolerance": int(agree.sum()),
            "synchronous_error": stats(err_sync),
            "relative_tilt_max_error": stats(err_max),
        },
    }


def plot_sweep(
    out_dir: str | Path,
    x: str,
    y: str,
    z: Sequence[str] | None = None,
    where: Mapping[str, float] | None = None,
    linear_theory: bool = True,
) -> list[Path]:
    """Heat maps of ``z`` (default :data:`DEFAULT_FIGURES`) and the regime map, PNG and HTML.

    Written next to the records, in ``DIR/maps/``; returns the files.
    """
    out_dir = Path(out_dir)
    records = read_records(out_dir)
    if records.num_rows == 0:
        raise SpecError(f"no records under {out_dir} (run seal-rig sweep first)")
    table = _select(records, x, y, where or {})
    xv, yv = _float_column(table, x), _float_column(table, y)
    grid = _Grid(xv, yv)
    maps = out_dir / "maps"
    maps.mkdir(exist_ok=True)
    files: list[Path] = []
    # regime map
    codes = _regime_codes(table)
    fig = Figure(figsize=(9.5, 5.6), layout="constrained")
    ax = fig.add_subplot()
    cmap = ListedColormap([REGIME_COLOURS[r] for r in REGIMES])
    norm = BoundaryNorm(np.arange(len(REGIMES) + 1) - 0.5, len(REGIMES))
    if grid.is_grid:
        ax.pcolormesh(
            _Grid.edges(grid.xs), _Grid.edges(grid.ys), grid.values(codes), cmap=cmap, norm=norm
        )
        _boundaries(ax, grid, codes)
    else:
        ax.scatter(xv, yv, c=codes, cmap=cmap, norm=norm, s=40, edgecolors="black", lw=0.3)
    info: dict[str, Any] = {}
    base = _base_of(out_dir)
    if linear_theory and base is not None:
        info = _linear_overlay(ax, base, x, y, grid.xs, grid.ys)
    handles = [Patch(color=REGIME_COLOURS[r], label=r) for r in REGIMES if r in REGIMES]
    extra = ax.get_legend_handles_labels()
    ax.legend(handles=handles + extra[0], fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.set_xlabel(_label(x))
    ax.set_ylabel(_label(y))
    if grid.is_grid:
        x_edges, y_edges = _Grid.edges(grid.xs), _Grid.edges(grid.ys)
        ax.set_xlim(float(x_edges[0]), float(x_edges[-1]))
        ax.set_ylim(float(y_edges[0]), float(y_edges[-1]))
    ax.set_title(f"regimes ({table.num_rows} cases); thick line: contact boundary")
    path = maps / "regimes.png"
    fig.savefig(path, dpi=110)
    files.append(path)
    # heat maps
    for name in z or DEFAULT_FIGURES:
        vals = _float_column(table, name)
        fig = Figure(figsize=(7.0, 5.0), layout="constrained")
        ax = fig.add_subplot()
        finite = vals[np.isfinite(vals)]
        vmax = float(np.percentile(finite, 99)) if finite.size else None
        m: ScalarMappable
        if grid.is_grid:
            m = ax.pcolormesh(
                _Grid.edges(grid.xs), _Grid.edges(grid.ys), grid.values(vals), vmax=vmax
            )
            _boundaries(ax, grid, codes)
        else:
            m = ax.scatter(xv, yv, c=vals, s=40, vmax=vmax)
        fig.colorbar(m, ax=ax, label=name)
        ax.set_xlabel(_label(x))
        ax.set_ylabel(_label(y))
        ax.set_title(f"{name} (black lines: regime boundaries)")
        path = maps / f"map_{name.replace('.', '_')}.png"
        fig.savefig(path, dpi=110)
        files.append(path)
    if linear_theory and "relative_tilt_rad.max" in table.column_names:
        cmp_ = linear_comparison(table)
        info["linear_comparison"] = cmp_["summary"]
        ratio = np.log10(cmp_["ratio_max"])
        fig = Figure(figsize=(7.0, 5.0), layout="constrained")
        ax = fig.add_subplot()
        lim = max(
            1.0,
            float(np.nanmax(np.abs(ratio[np.isfinite(ratio)])))
            if np.any(np.isfinite(ratio))
            else 1.0,
        )
        kw: dict[str, Any] = {"cmap": "RdBu_r", "vmin": -lim, "vmax": lim}
        if grid.is_grid:
            m = ax.pcolormesh(_Grid.edges(grid.xs), _Grid.edges(grid.ys), grid.values(ratio), **kw)
            _boundaries(ax, grid, codes)
        else:
            m = ax.scatter(xv, yv, c=ratio, s=40, **kw)
        fig.colorbar(m, ax=ax, label="log10(gamma* max: run / linear theory)")
        thick = np.array([c == "thick_film" for c in cmp_["class"]])
        ax.scatter(
            xv[thick], yv[thick], marker="x", color="black", s=18, label="thick film, stable"
        )
        if base is not None:
            _linear_overlay(ax, base, x, y, grid.xs, grid.ys)
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(0.0, -0.12))
        ax.set_xlabel(_label(x))
        ax.set_ylabel(_label(y))
        ax.set_title("nonlinear run against the linear theory (0 = agreement)")
        path = maps / "map_linear_ratio.png"
        fig.savefig(path, dpi=110)
        files.append(path)
    counts = {r: int(np.sum(codes == i)) for i, r in enumerate(REGIMES)}
    (maps / "maps.json").write_text(
        json.dumps({"x": x, "y": y, "cases": table.num_rows, "regimes": counts, **info}, indent=2)
    )
    files.append(maps / "maps.json")
    varied = _varied(records, (x, y, *(where or {})))
    keep = ["case_index", "regime", "status", "case_wall_time_s", "worker", *varied]
    rows = records.select([c for c in keep if c in records.column_names]).to_pylist()
    write_sweep_index(out_dir, files, x, y, counts, rows, varied, info)
    files.append(maps / "index.html")
    return files


def plot_chart(
    p: SealParameters, speeds: np.ndarray, runouts: np.ndarray, out_dir: str | Path
) -> tuple[list[Path], dict[str, Any]]:
    """The linear theory of ``p`` (Fig. 4 and the stability chart): PNG and chart.json."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    ch = linear.chart(p, speeds, runouts)
    fig = Figure(figsize=(12.0, 4.2), layout="constrained")
    a1, a2, a3 = fig.subplots(1, 3)
    for k, gr in enumerate(runouts):
        a1.plot(speeds, ch.relative_tilt_max[:, k] * 1e3, label=f"gamma_r = {gr * 1e3:g} mrad")
    a1.set_xlabel(_label("shaft_speed"))
    a1.set_ylabel("relative tilt gamma* max (mrad)")
    a1.set_title("steady forced response (linear)")
    a1.legend(fontsize=7)
    a2.plot(speeds, ch.growth_rate, color="black")
    a2.axhline(0.0, color="grey", lw=0.8)
    for n in ch.thresholds:
        a2.axvline(n, color="navy", ls="--", label=f"threshold {n:.0f} rad/s")
    a2.set_xlabel(_label("shaft_speed"))
    a2.set_ylabel("largest Re(eigenvalue) (1/s)")
    a2.set_title("stability of the free seal")
    if ch.thresholds:
        a2.legend(fontsize=7)
    # Fig. 4: normalised relative tilt against normalised run-out, a few speeds
    c0_tilt = p.clearance / p.outer_radius
    for i in np.linspace(0, len(speeds) - 1, min(5, len(speeds))).astype(int):
        a3.plot(
            runouts / c0_tilt,
            ch.relative_tilt_max[i] / c0_tilt,
            marker="o",
            ms=3,
            label=f"n = {speeds[i]:.0f} rad/s",
        )
    a3.set_xlabel("gamma_r r_o / C0")
    a3.set_ylabel("gamma* max r_o / C0")
    a3.set_title("normalised relative tilt (cf. Fig. 4)")
    a3.legend(fontsize=7)
    png = out_dir / "chart.png"
    fig.savefig(png, dpi=110)
    doc = {
        "speeds_rad_s": speeds.tolist(),
        "runouts_rad": runouts.tolist(),
        "relative_tilt_max_rad": ch.relative_tilt_max.tolist(),
        "synchronous_rad": ch.synchronous.tolist(),
        "h_min_m": ch.h_min.tolist(),
        "growth_rate_per_s": ch.growth_rate.tolist(),
        "whirl_ratio": ch.whirl_ratio.tolist(),
        "stability_thresholds_rad_s": ch.thresholds,
        "contact_onset_runout_rad": [
            None if not math.isfinite(v) else float(v) for v in ch.contact_runout
        ],
    }
    js = out_dir / "chart.json"
    js.write_text(json.dumps(doc, indent=2))
    return [png, js], doc
