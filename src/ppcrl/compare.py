"""`ppcrl compare`: one scenario under several controllers, on the same draws.

Every controller flies the same resolved scenario (same initial conditions, Δη, noise and
disturbance draws: they come from sim.seed, not from the controller), batched in one call.
The folder gets compare.json (each controller's metrics), compare.md (one table) and
figures/compare.png (RMS position error and worst |ω|/ζ over time, overlaid).
"""

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ppcrl import run_folder
from ppcrl.core.kinds import KINDS
from ppcrl.engine.setup import resolve
from ppcrl.engine.simulate import simulate_runs
from ppcrl.errors import ScenarioError
from ppcrl.result import Result
from ppcrl.scenario import load_scenario

#: (metric, column title): short enough that the console table fits 80 columns
COLUMNS = (
    ("rmse", "RMSE m"),
    ("steady_rmse", "steady m"),
    ("max_funnel_ratio", "max ω/ζ"),
    ("funnel_violations", "viol."),
    ("convergence_time_s", "conv. s"),
    ("control_energy", "energy"),
    ("min_separation_m", "sep. m"),
)


def parse_controllers(text: str) -> list[str]:
    """'ppc-rl,no-rl' → ['ppc-rl', 'no-rl']; ScenarioError naming --controllers if bad."""
    kinds = [k.strip() for k in text.split(",") if k.strip()]
    bad = [k for k in kinds if k not in KINDS]
    if not kinds or bad or len(set(kinds)) != len(kinds):
        raise ScenarioError(
            "--controllers",
            f"must list distinct controllers from {', '.join(KINDS)}, separated by commas",
        )
    return kinds


def _fmt(x: Any) -> str:
    if x is None:
        return "–"
    return str(x) if isinstance(x, int) else f"{x:.3g}"


def table_rows(results: dict[str, Result]) -> list[list[str]]:
    return [[k, *(_fmt(r.metrics.get(c)) for c, _ in COLUMNS)] for k, r in results.items()]


def figure(results: dict[str, Result]) -> Figure:
    """RMS |ω| over the followers (log scale) and the worst |ω|/ζ, per controller."""
    fig = Figure(figsize=(8, 6))
    FigureCanvasAgg(fig)
    top, bottom = fig.add_subplot(2, 1, 1), fig.add_subplot(2, 1, 2)
    for n, (kind, r) in enumerate(results.items()):
        keep = r.finite
        w = np.stack([r.series(f"omega_{a}") for a in "xyz"])[:, keep]
        z = np.stack([r.series(f"zeta_{a}") for a in "xyz"])[:, keep]
        with np.errstate(invalid="ignore"):
            rms = np.sqrt(np.nanmean(w**2, axis=(0, 2)))
            worst = np.nanmax(np.abs(w) / z, axis=(0, 2))
        top.semilogy(r.t[keep], rms, lw=1.2, color=f"C{n}", label=kind)
        bottom.plot(r.t[keep], worst, lw=1.2, color=f"C{n}", label=kind)
    bottom.axhline(1.0, color="k", ls="--", lw=1, label="funnel edge")
    top.set_ylabel("RMS |ω| (m)")
    bottom.set_ylabel("worst |ω|/ζ")
    bottom.set_xlabel("t (s)")
    for ax in (top, bottom):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.subplots_adjust(left=0.1, right=0.98, bottom=0.09, top=0.95, hspace=0.25)
    return fig


def compare(
    name_or_path: str,
    controllers: Sequence[str],
    out: Path | None,
    overrides: Sequence[str] = (),
) -> tuple[dict[str, Result], Path]:
    """Run the controllers on the same scenario and draws; write the folder; (results, out)."""
    scenario = load_scenario(name_or_path, overrides)
    for k in controllers:
        resolve(scenario, k)  # a controller that cannot run this scenario fails here
    every = scenario.sim.log_every or 1
    out = run_folder.default_out(scenario.name, "compare") if out is None else Path(out)
    spot = run_folder.reserve(out)
    try:
        runs = simulate_runs([resolve(scenario, k) for k in controllers], log_every=every)
        results = dict(zip(controllers, runs, strict=True))
        data = {k: r.metrics for k, r in results.items()}
        (spot.tmp / "compare.json").write_text(
            json.dumps(data, indent=1, default=float, allow_nan=True) + "\n", encoding="utf-8"
        )
        header = ["controller", *(title for _, title in COLUMNS)]
        lines = [
            f"# {scenario.name}: {', '.join(controllers)} on the same draws (seed "
            f"{scenario.sim.seed})",
            "",
            "| " + " | ".join(header) + " |",
            "|" + "---|" * len(header),
        ]
        lines += ["| " + " | ".join(row) + " |" for row in table_rows(results)]
        (spot.tmp / "compare.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
        (spot.tmp / "figures").mkdir()
        figure(results).savefig(spot.tmp / "figures" / "compare.png", dpi=110)
        run_folder.put_in_place(spot)
    except BaseException:
        run_folder.discard(spot)
        raise
    return results, out
