"""Measures the study defines on top of the run metrics: pure functions of arrays and dicts.

- convergence_time: when a non-negative signal falls and stays below a share of its peak.
- turning_points: slope sign reversals, counted with a hysteresis band (ignores jitter).
- overshoot: the excursion past zero against the initial sign, relative to |initial|.
- stats: mean ± std (ddof 1), min, max over runs.
- gain_condition: the paper's condition (24).
- candidate matching: how far each Table 3 candidate lies from the paper's magnitudes.
"""

import math
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

CITATION = (
    'Qiang, Han, Sun, "Learning-Based Optimal Control for Multiple Fixed-Wing UAVs '
    'with Prescribed Performance", Machines 2026, 14, 583'
)
#: Table 3 of the paper: MSE, RMSE, MAE per configuration.
PAPER_TABLE3: dict[str, dict[str, float]] = {
    "ppc-rl": {"mse": 0.000999, "rmse": 0.031613, "mae": 0.009885},
    "no-ppc": {"mse": 0.030153, "rmse": 0.173645, "mae": 0.129873},
    "no-rl": {"mse": 0.002762, "rmse": 0.052556, "mae": 0.028103},
}
#: Table 2 of the paper: (k_c, k_a) → convergence time (s), learning oscillation.
PAPER_TABLE2: list[dict[str, Any]] = [
    {"case": "nominal", "k_c": 0.8, "k_a": 1.0, "convergence_time_s": 11.7, "oscillation": "low"},
    {"case": "low-kc", "k_c": 0.4, "k_a": 1.0, "convergence_time_s": 17.0, "oscillation": "low"},
    {"case": "high-kc", "k_c": 1.2, "k_a": 1.0, "convergence_time_s": 8.8, "oscillation": "medium"},
    {
        "case": "high-ka",
        "k_c": 0.8,
        "k_a": 1.2,
        "convergence_time_s": 13.0,
        "oscillation": "medium",
    },
]

#: Table 3 candidates: (key, window, metric-suffix, description).
CANDIDATES: list[tuple[str, str, str, str]] = [
    ("omega_whole", "whole", "", "raw ω (m), whole run"),
    ("omega_steady", "steady", "", "raw ω (m), steady window"),
    ("e_whole", "whole", "_e", "transformed e, whole run"),
    ("e_steady", "steady", "_e", "transformed e, steady window"),
    ("norm_whole", "whole", "_norm", "normalised ω/ζ, whole run"),
    ("norm_steady", "steady", "_norm", "normalised ω/ζ, steady window"),
]

#: a candidate "matches" the paper when every entry lies within this factor of it
MATCH_FACTOR = 2.0


def finite(x: Any) -> float | None:
    """A float, or None where x is None or not finite (JSON has no inf/NaN)."""
    if x is None:
        return None
    f = float(x)
    return f if math.isfinite(f) else None


def convergence_time(t: np.ndarray, y: np.ndarray, share: float = 0.02) -> float | None:
    """First time after which y stays below share·max(y); None if it never settles.

    y is a non-negative signal (e.g. the actor output ‖χ̂_aᵀφ‖). A signal that is zero
    throughout has converged at t[0].
    """
    y = np.asarray(y, dtype=float)
    ok = np.isfinite(y)
    if not ok.any():
        return None
    t, y = np.asarray(t)[ok], y[ok]
    peak = float(np.max(y))
    if peak <= 0.0:
        return float(t[0])
    above = np.flatnonzero(y >= share * peak)
    last = int(above[-1])
    if last + 1 >= len(y):
        return None
    return float(t[last + 1])


def turning_points(y: np.ndarray, band: float) -> int:
    """Slope sign reversals of y that move at least `band` back from the last extreme.

    The first move of at least `band` fixes the initial direction and is not counted.
    """
    y = np.asarray(y, dtype=float)
    y = y[np.isfinite(y)]
    if len(y) < 2:
        return 0
    count = 0
    direction = 0  # +1 rising, −1 falling, 0 not yet known
    hi = lo = float(y[0])
    for v in y[1:]:
        if direction == 0:
            hi, lo = max(hi, v), min(lo, v)
            if v - lo >= band:
                direction, hi = 1, v
            elif hi - v >= band:
                direction, lo = -1, v
        elif direction == 1:
            if v > hi:
                hi = v
            elif hi - v >= band:
                count, direction, lo = count + 1, -1, v
        else:
            if v < lo:
                lo = v
            elif v - lo >= band:
                count, direction, hi = count + 1, 1, v
    return count


def overshoot(y: np.ndarray, relative: bool = True) -> float:
    """Largest excursion past zero against the sign of y[0] (0 if none).

    relative: divide by |y[0]|; otherwise in the units of y.
    """
    y = np.asarray(y, dtype=float)
    y = y[np.isfinite(y)]
    if len(y) == 0 or y[0] == 0.0:
        return 0.0
    past = float(max(0.0, (-np.sign(y[0]) * y).max()))
    return past / abs(float(y[0])) if relative else past


def stats(values: Iterable[Any]) -> dict[str, Any]:
    """mean, std (ddof 1), min, max and n over the finite values; n_missing for the rest."""
    raw = list(values)
    vals = np.array([v for v in (finite(x) for x in raw) if v is not None], dtype=float)
    n = len(vals)
    out: dict[str, Any] = {"n": n, "n_missing": len(raw) - n}
    if n == 0:
        out.update(mean=None, std=None, min=None, max=None)
        return out
    out.update(
        mean=float(vals.mean()),
        std=float(vals.std(ddof=1)) if n > 1 else 0.0,
        min=float(vals.min()),
        max=float(vals.max()),
    )
    return out


def gain_condition(k_c: float, k_a: float) -> bool:
    """The paper's condition (24): k_a > 1/2 and k_a > k_c > k_a/2."""
    return k_a > 0.5 and k_a > k_c > k_a / 2.0


def candidate_values(metrics: dict[str, Any]) -> dict[str, dict[str, float | None]]:
    """{candidate: {mse, rmse, mae}} from a run's metrics (see CANDIDATES)."""
    out = {}
    for key, window, suf, _ in CANDIDATES:
        c = metrics["candidates"][window]
        out[key] = {m: finite(c[f"{m}{suf}"]) for m in ("mse", "rmse", "mae")}
    return out


def log_ratio(measured: float | None, paper: float) -> float | None:
    """log10(measured/paper), None when measured is missing or not positive."""
    if measured is None or measured <= 0.0:
        return None
    return math.log10(measured / paper)


def match_candidates(
    values: dict[str, dict[str, dict[str, float | None]]],
    configs: Sequence[str] = ("ppc-rl", "no-ppc", "no-rl"),
) -> dict[str, Any]:
    """Compare each candidate with the paper's Table 3.

    values: {config: {candidate: {mse, rmse, mae}}}. For each candidate: the log10 ratios
    per config and metric, the worst |log10 ratio| (None if any entry is missing or zero),
    whether every entry lies within MATCH_FACTOR, and whether the configurations rank in
    the paper's order on MSE. Returns {"candidates": {...}, "matching": [...], "closest"}.
    """
    res: dict[str, Any] = {}
    for key, _, _, desc in CANDIDATES:
        ratios: dict[str, dict[str, float | None]] = {}
        worst: float | None = 0.0
        for cfg in configs:
            ratios[cfg] = {}
            for m in ("mse", "rmse", "mae"):
                r = log_ratio(values[cfg][key][m], PAPER_TABLE3[cfg][m])
                ratios[cfg][m] = r
                worst = None if r is None or worst is None else max(worst, abs(r))
        mse = [values[cfg][key]["mse"] for cfg in ("ppc-rl", "no-rl", "no-ppc")]
        known = [v for v in mse if v is not None]
        ordered = len(known) == 3 and known[0] < known[1] < known[2]
        res[key] = {
            "description": desc,
            "log10_ratio": ratios,
            "worst_abs_log10_ratio": worst,
            "worst_factor": None if worst is None else 10.0**worst,
            "matches": worst is not None and worst <= math.log10(MATCH_FACTOR),
            "paper_order_on_mse": bool(ordered),
        }
    scored = [
        (v["worst_abs_log10_ratio"], k)
        for k, v in res.items()
        if v["worst_abs_log10_ratio"] is not None
    ]
    closest = min(scored)[1] if scored else None
    return {
        "candidates": res,
        "matching": [k for k, v in res.items() if v["matches"]],
        "closest": closest,
        "match_factor": MATCH_FACTOR,
    }


def quadratic_cost(metrics: dict[str, Any], n_uavs: int, dt: float) -> float | None:
    """J = Σ_UAVs ∫ (ωᵀω + UᵀU) dt: raw error, the same for every controller variant.

    ∫ωᵀω dt is recovered from the whole-run MSE (mean over samples and axes) and the
    sample count; UᵀU from control_energy. None for a diverged run.
    """
    if metrics.get("diverged"):
        return None
    samples = (int(metrics["steps"]) + 1) * n_uavs
    return finite(metrics["mse"] * 3.0 * samples * dt + metrics["control_energy"])
