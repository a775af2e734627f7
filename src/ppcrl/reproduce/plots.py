"""Study figures: Fig. 3d, Fig. 4d (without PPC), Fig. 8 (gain cases), Fig. 9 (ablation).

matplotlib Figure + FigureCanvasAgg, no pyplot state. Figs 3–7 of a single run come from
`ppcrl.figures.run_figures`.
"""

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ppcrl.figures import uav_lines

if TYPE_CHECKING:
    from ppcrl.result import Result

DPI = 100


def _save(fig: Figure, path: Path) -> str:
    FigureCanvasAgg(fig)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    return str(path)


def _funnel(ax: Any, t: np.ndarray, zeta: np.ndarray, label: str = "±ζ (PPC bound)") -> None:
    ax.plot(t, zeta, "k--", lw=1, label=label)
    ax.plot(t, -zeta, "k--", lw=1)


def fig3d(res: "Result", tuned: "Result", path: Path) -> str:
    """Fig. 3d: ω_z without PPC (same c, tuned c), with the funnel it does not enforce."""
    fig = Figure(figsize=(8, 5.6))
    for k, (r, title) in enumerate(
        (
            (res, f"(a) No-PPC, same c = {res.scenario.controller.c:g}"),
            (tuned, f"(b) No-PPC, tuned c = {tuned.scenario.controller.c:g}"),
        )
    ):
        ax = fig.add_subplot(2, 1, k + 1)
        keep = r.valid
        t = r.t[keep]
        uav_lines(ax, t, r.series("omega_z")[keep], "ω_z (m)")
        _funnel(ax, t, r.series("zeta_z")[keep].max(axis=1))
        ax.set_title(title, fontsize=9)
        ax.legend(fontsize=7, ncol=5, loc="upper right")
    fig.axes[-1].set_xlabel("t (s)")
    fig.suptitle("Fig. 3d analogue: z error without prescribed performance control")
    return _save(fig, path)


def fig4d(no_ppc: "Result", ppc: "Result", path: Path) -> str:
    """Fig. 4d: pitch error Δθ without PPC, and with it for comparison (deg)."""
    fig = Figure(figsize=(8, 5.6))
    for k, (r, title) in enumerate(((no_ppc, "(a) No-PPC, same c"), (ppc, "(b) PPC-RL"))):
        ax = fig.add_subplot(2, 1, k + 1)
        keep = r.valid
        t = r.t[keep]
        uav_lines(ax, t, np.degrees(r.attitude_errors()["dtheta"][keep]), "Δθ (deg)")
        ax.set_title(title + " (the position-level design puts no funnel on pitch)", fontsize=9)
        ax.legend(fontsize=7, ncol=4, loc="upper right")
    fig.axes[-1].set_xlabel("t (s)")
    fig.suptitle("Fig. 4d analogue: pitch error without prescribed performance control")
    return _save(fig, path)


def fig8(runs: dict[str, "Result"], cases: list[dict[str, Any]], path: Path) -> str:
    """Fig. 8: actor weights (per node, mean over outputs) for the four gain cases."""
    fig = Figure(figsize=(10, 7))
    letters = "abcd"
    for k, case in enumerate(cases):
        r = runs[case["case"]]
        ax = fig.add_subplot(2, 2, k + 1)
        keep = r.valid
        t = r.t[keep]
        m = r.log.shape[2] if r.log is not None else 0
        for i in range(m):
            for j in range(r.nodes):
                ax.plot(
                    t,
                    r.series(f"wa_{j + 1}")[keep, i],
                    lw=0.7,
                    color=f"C{i % 10}",
                    label=f"UAV {i + 1}" if j == 0 else None,
                )
        tc = case["nominal"]["convergence_time_s"]
        if tc is not None:
            ax.axvline(tc, color="k", ls=":", lw=1, label="convergence of ‖χ̂_aᵀφ‖")
        flag = "meets (24)" if case["meets_condition_24"] else "violates (24)"
        ax.set_title(
            f"({letters[k]}) k_c = {case['k_c']:g}, k_a = {case['k_a']:g} ({flag})", fontsize=9
        )
        ax.set_xlabel("t (s)")
        ax.set_ylabel("actor weights χ̂_a (–)")
        ax.grid(alpha=0.3)
        if k == 0:
            ax.legend(fontsize=7, ncol=2)
    fig.suptitle("Fig. 8 analogue: actor weights under different learning gains")
    return _save(fig, path)


def fig9(
    nominal: dict[str, "Result"],
    curves: dict[str, dict[str, np.ndarray]],
    labels: dict[str, str],
    path: Path,
) -> str:
    """Fig. 9: RMS position error of the ablation cases (nominal run and over seeds)."""
    fig = Figure(figsize=(8, 8.4))
    ref = nominal["ppc-rl"]
    keep = ref.valid
    t = ref.t[keep]
    zeta = ref.series("zeta_x")[keep].max(axis=1)
    mu_inf = float(ref.scenario.funnel.mu_inf)
    panels = (
        ("(a) without prescribed performance control", ("ppc-rl", "no-ppc", "no-ppc-tuned")),
        ("(b) without reinforcement learning", ("ppc-rl", "no-rl")),
    )
    colours = {"ppc-rl": "C0", "no-rl": "C2", "no-ppc": "C3", "no-ppc-tuned": "C1", "literal": "C7"}
    for k, (title, names) in enumerate(panels):
        ax = fig.add_subplot(3, 1, k + 1)
        for n in names:
            r = nominal[n]
            w = np.stack([r.series(f"omega_{a}") for a in "xyz"])
            rms = np.sqrt(np.nanmean(w**2, axis=(0, 2)))
            ax.plot(r.t[r.valid], rms[r.valid], lw=1.2, color=colours[n], label=labels[n])
        ax.plot(t, zeta, "k--", lw=1, label="ζ (funnel)")
        ax.axhline(mu_inf, color="k", ls=":", lw=0.8, label="μ∞")
        ax.set_yscale("log")
        ax.set_ylim(1e-4, None)
        ax.set_ylabel("RMS ω (m)")
        ax.set_title(title + ", nominal run", fontsize=9)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7, ncol=3)
    ax = fig.add_subplot(3, 1, 3)
    for n in ("ppc-rl", "no-rl", "no-ppc", "no-ppc-tuned"):
        c = curves.get(n)
        if c is None:
            continue
        ax.plot(c["t"], c["mean"], lw=1.2, color=colours[n], label=labels[n])
        ax.fill_between(c["t"], c["lo"], c["hi"], color=colours[n], alpha=0.15, lw=0)
    ax.plot(t, zeta, "k--", lw=1, label="ζ (funnel)")
    ax.set_yscale("log")
    ax.set_ylim(1e-4, None)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("RMS ω (m)")
    ax.set_title("(c) mean over the seeded starts (band: 10th–90th percentile)", fontsize=9)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7, ncol=3)
    fig.suptitle("Fig. 9 analogue: ablation, RMS over UAVs and axes of the position error")
    return _save(fig, path)
