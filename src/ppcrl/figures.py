"""Paper-style figures of one run (analogues of Figs 3–7), matplotlib without pyplot state."""

import io
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter

if TYPE_CHECKING:
    from ppcrl.result import Result

MAX_LINES = 12  # followers drawn individually; above this an evenly thinned subset


def _uavs(m: int) -> np.ndarray:
    return np.unique(np.linspace(0, m - 1, min(m, MAX_LINES)).round().astype(int))


def uav_lines(
    ax, t: np.ndarray, y: np.ndarray, ylabel: str, uavs: "np.ndarray | range | None" = None
) -> None:
    """Draw y[:, i] against t for each UAV i (labelled 'UAV i+1'), with a y label and grid."""
    for i in range(y.shape[1]) if uavs is None else uavs:
        ax.plot(t, y[:, i], lw=1, label=f"UAV {i + 1}")
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)


#: samples drawn per line at most (an 880-pixel-wide axis shows no more)
MAX_POINTS = 2000


def _drawn(res: "Result") -> np.ndarray:
    """Indices of the samples drawn: the finite ones, evenly thinned to MAX_POINTS (the
    last kept)."""
    idx = np.flatnonzero(res.finite)
    if idx.size <= MAX_POINTS:
        return idx
    step = -(-idx.size // MAX_POINTS)
    return np.unique(np.append(idx[::step], idx[-1]))


def _finish(fig: Figure) -> Figure:
    """Margins fixed in inches (no layout engine: it draws every figure twice)."""
    FigureCanvasAgg(fig)
    h = fig.get_figheight()
    fig.subplots_adjust(left=0.1, right=0.98, bottom=0.55 / h, top=1 - 0.5 / h, hspace=0.35)
    return fig


def _grid(n: int, title: str, height: float = 2.4) -> tuple[Figure, list]:
    fig = Figure(figsize=(8, height * n))
    # one time axis: only the bottom panel carries x tick labels
    axes = list(fig.subplots(n, 1, sharex=True, squeeze=False)[:, 0])
    fig.suptitle(title)
    return fig, axes


def fig3_position_errors(res: "Result") -> Figure:
    """Fig. 3: ω on x, y, z for each UAV inside ±ζ (dashed)."""
    t, keep = res.t, _drawn(res)
    fig, axes = _grid(3, f"Position errors and funnels ({res.resolved.kind})")
    for ax, axis in zip(axes, "xyz", strict=True):
        w, z = res.series(f"omega_{axis}"), res.series(f"zeta_{axis}")
        uav_lines(ax, t[keep], w[keep], f"ω_{axis} (m)", _uavs(w.shape[1]))
        ax.plot(t[keep], z[keep].max(axis=1), "k--", lw=1, label="±ζ")
        ax.plot(t[keep], -z[keep].max(axis=1), "k--", lw=1)
    axes[-1].set_xlabel("t (s)")
    axes[0].legend(fontsize=7, ncol=6, loc="upper right")
    return _finish(fig)


def fig4_attitude_errors(res: "Result") -> Figure:
    """Fig. 4: speed, course and pitch errors relative to the leader."""
    t, keep = res.t, _drawn(res)
    att = res.attitude_errors()
    fig, axes = _grid(3, "Speed, course and pitch errors relative to the leader")
    rows = (
        ("dv", "Δv (m/s)", 1.0),
        ("dpsi", "Δψ (deg)", 180 / np.pi),
        ("dtheta", "Δθ (deg)", 180 / np.pi),
    )
    for ax, (key, label, scale) in zip(axes, rows, strict=True):
        uav_lines(ax, t[keep], att[key][keep] * scale, label, _uavs(att[key].shape[1]))
    axes[-1].set_xlabel("t (s)")
    axes[0].legend(fontsize=7, ncol=6, loc="upper right")
    return _finish(fig)


def fig5_weights(res: "Result") -> Figure:
    """Fig. 5: actor and critic weights (per node, mean over the three outputs)."""
    t, keep = res.t, _drawn(res)
    fig, axes = _grid(2, "Actor (a) and critic (b) weights", height=3.0)
    for ax, pre, name in ((axes[0], "wa", "actor"), (axes[1], "wc", "critic")):
        for i in _uavs(res.resolved.count)[:4]:
            for j in range(res.nodes):
                ax.plot(
                    t[keep],
                    res.series(f"{pre}_{j + 1}")[keep, i],
                    lw=0.8,
                    color=f"C{i % 10}",
                    label=f"UAV {i + 1}" if j == 0 else None,
                )
        ax.set_ylabel(f"{name} weights χ̂")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))  # beside, not over
    axes[-1].set_xlabel("t (s)")
    fig = _finish(fig)
    fig.subplots_adjust(right=0.86)
    return fig


_PLAIN = FuncFormatter(lambda value, _pos: f"{value:g}")


def _per_uav(res: "Result", name: str, label: str, title: str, log: bool = False) -> Figure:
    t, keep = res.t, _drawn(res)
    y = res.series(name)
    idx = _uavs(y.shape[1])[:4]
    fig, axes = _grid(len(idx), title, height=2.0)
    for ax, i in zip(axes, idx, strict=True):
        ax.plot(t[keep], y[keep, i], lw=1, color=f"C{i % 10}")
        if log:
            ax.set_yscale("symlog", linthresh=1e-3)
            ax.yaxis.set_major_formatter(_PLAIN)  # 0.001, 1, 100: no mathtext to typeset
        ax.set_ylabel(f"{label}{i + 1}")
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("t (s)")
    return _finish(fig)


FIGURES = {
    "fig3_position_errors": fig3_position_errors,
    "fig4_attitude_errors": fig4_attitude_errors,
    "fig5_weights": fig5_weights,
    "fig6_costs": lambda res: _per_uav(res, "cost_V", "V", "Cost V_i = eᵀe + UᵀU", log=True),
    "fig7_adaptive": lambda res: _per_uav(res, "psi_hat", "Ψ̂", "Adaptive laws Ψ̂_i"),
}
"""The paper-style figures of a run by file stem, each a function Result → Figure."""


def run_figures(res: "Result", names: Sequence[str] | None = None) -> dict[str, Figure]:
    """The paper-style figures of one run, by file stem (`FIGURES`, all by default, else
    those named): matplotlib Figures, drawn without pyplot and written nowhere."""
    if res.log is None:
        raise ValueError("figures need a time series (sim.log_every > 0)")
    return {name: FIGURES[name](res) for name in (FIGURES if names is None else names)}


def save_figures(
    res: "Result", out_dir: str | Path, names: Sequence[str] | None = None
) -> list[str]:
    """Write run_figures(res, names) as <stem>.png into out_dir (made if missing); their
    paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for stem, fig in run_figures(res, names).items():
        fig.savefig(out / f"{stem}.png", dpi=110, pil_kwargs={"compress_level": 3})
        paths.append(str(out / f"{stem}.png"))
    return paths


def warm_up() -> None:
    """Draw a small figure into memory, so that the fonts are loaded and the first glyphs
    rendered before a run's figures are (a process that draws them later waits less)."""
    fig = Figure(figsize=(2, 2))
    ax = fig.add_subplot()
    ax.plot([0.0, 1.0], [0.0, 1.0], lw=1, label="UAV 1")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("ω_x (m)")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.suptitle("warm-up")
    fig.savefig(io.BytesIO(), format="png", dpi=50)
