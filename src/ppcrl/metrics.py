"""Run metrics from the kernel's streaming accumulators (no time series needed).

Definitions (ω is the *true* position error, m, per axis; samples are t_k = k·dt, k = 0..n):
- mse, rmse, mae: mean over samples and the three axes of ω², its root, mean |ω|.
- steady_*: the same over the last `sim.steady_fraction` of the horizon (default 20%).
- candidates: the same statistics of the transformed error e and of ω/ζ (for Table 3).
- max_funnel_ratio: max of |ω_k|/ζ_k; funnel_violations: samples (per UAV) with a ratio ≥ 1.
- min_separation_m: min over follower pairs and checked samples of their distance.
- control_energy: Σ_UAVs ∫ UᵀU dt (m²/s) with U = V* − V_r, the commanded velocity vector
  (from v*, ψ*, θ*) minus the leader velocity the controller used (rectangle rule).
- convergence_time_s: the earliest time after which every |ω_k| ≤ μ∞ (null if never).
- lost_uavs: the numbers of the followers lost, from 1 as everywhere (``faults.loss.uav``,
  per_uav's ``uav``, tables and figures: "UAV 1").
"""

import math
from typing import Any

import numpy as np

from ppcrl.core import layout as L


def _stats(acc: np.ndarray, base: int, count: float) -> dict[str, float]:
    n = max(3.0 * count, 1.0)
    mse, mae = acc[base] / n, acc[base + 1] / n
    mse_e, mae_e = acc[base + 2] / n, acc[base + 3] / n
    mse_q, mae_q = acc[base + 4] / n, acc[base + 5] / n
    return {
        "mse": mse,
        "rmse": math.sqrt(mse),
        "mae": mae,
        "mse_e": mse_e,
        "rmse_e": math.sqrt(mse_e),
        "mae_e": mae_e,
        "mse_norm": mse_q,
        "rmse_norm": math.sqrt(mse_q),
        "mae_norm": mae_q,
    }


def _block(acc: np.ndarray, dt: float, n: int) -> dict[str, Any]:
    """Metrics of a set of agents; acc is (NACC, m) summed over its columns where needed."""
    tot = acc.sum(axis=1)
    whole = _stats(tot, L.A_W2, tot[L.A_N])
    steady = _stats(tot, L.A_STEADY, tot[L.A_N_STEADY])
    last_bad = acc[L.A_LAST_BAD].max() if acc.shape[1] else -1.0
    never = last_bad >= n or any(acc[L.A_N] == 0)
    conv = None if never else float((last_bad + 1.0) * dt)
    out: dict[str, Any] = {
        "mse": whole["mse"],
        "rmse": whole["rmse"],
        "mae": whole["mae"],
        "steady_mse": steady["mse"],
        "steady_rmse": steady["rmse"],
        "steady_mae": steady["mae"],
        "max_funnel_ratio": float(acc[L.A_MAX_RATIO].max()),
        "max_funnel_ratio_measured": float(acc[L.A_MAX_RATIO_MEAS].max()),
        "funnel_violations": int(tot[L.A_VIOL]),
        "control_energy": float(tot[L.A_ENERGY]),
        "cost_integral": float(tot[L.A_COST]),
        "convergence_time_s": conv,
        "safety_active_s": float(tot[L.A_SAFE] * dt),
        "candidates": {
            "whole": whole,
            "steady": steady,
        },
    }
    return out


def run_metrics(
    acc: np.ndarray, racc: np.ndarray, dt: float, n: int, wall: float
) -> dict[str, Any]:
    """metrics.json content for one run: acc (NACC, M) its agents, racc (NRACC,) its run."""
    div_step = int(racc[L.R_DIV_STEP])
    out = _block(acc, dt, n)
    sep = float(racc[L.R_SEP_MIN])
    out["min_separation_m"] = sep if math.isfinite(sep) else None
    out["diverged"] = div_step >= 0
    out["diverged_time_s"] = div_step * dt if div_step >= 0 else None
    out["steps"] = n if div_step < 0 else div_step
    out["wall_time_s"] = wall
    if div_step >= 0:
        out["convergence_time_s"] = None
    out["lost_uavs"] = [int(i) + 1 for i in np.flatnonzero(np.isfinite(acc[L.A_LOST_T]))]
    per = []
    for i in range(acc.shape[1]):
        b = _block(acc[:, i : i + 1], dt, n)
        b.pop("candidates")
        b["uav"] = i + 1
        if div_step >= 0:
            b["convergence_time_s"] = None
        b["lost_time_s"] = float(acc[L.A_LOST_T, i]) if math.isfinite(acc[L.A_LOST_T, i]) else None
        per.append(b)
    out["per_uav"] = per
    return out
