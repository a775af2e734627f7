"""The study: which runs make up the reproduction, and the numbers drawn from each.

Every run is the built-in `paper` scenario with a few overrides:

- nominal: the paper's initial-error pattern (scaled into the funnel, see paper.toml), one
  run per configuration, logged every step (Table 3 as a single run, Figs 3–9);
- seeds: initial errors drawn uniformly inside 90% of the funnel, |ω_k(0)| ≤ 0.9·μ₀, from
  ``numpy.random.default_rng(seed)`` with ``sim.seed = seed`` (fair comparison, mean ± std);
  once clean (the paper's conditions) and once disturbed (bounded sinusoidal l(t) and Δη);
- tuning: No-PPC (and, for reference, PPC-RL) over a grid of c on separate tuning seeds,
  scored by J = Σ_UAVs ∫ (ωᵀω + UᵀU) dt, the same cost for every controller;
- gains: PPC-RL with the four (k_c, k_a) cases of Table 2, nominal and over the seeds;
- topology: the nominal runs over Fig. 1's graph with neighbour information
  (`ppcrl.reproduce.topology`).
"""

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ppcrl.engine.setup import Resolved, resolve
from ppcrl.engine.simulate import simulate_runs
from ppcrl.reproduce import measures as ms
from ppcrl.reproduce.topology import CASES as TOPOLOGY_CASES
from ppcrl.reproduce.topology import run_topology
from ppcrl.result import Result
from ppcrl.scenario import Scenario, load_scenario

#: configurations of the ablation, in report order: name → controller kind
CONFIGS: dict[str, str] = {
    "ppc-rl": "ppc-rl",
    "no-rl": "no-rl",
    "no-ppc": "no-ppc",
    "no-ppc-tuned": "no-ppc",
    "literal": "literal",
}
LABELS: dict[str, str] = {
    "ppc-rl": "PPC-RL",
    "no-rl": "No-RL",
    "no-ppc": "No-PPC (same c)",
    "no-ppc-tuned": "No-PPC (tuned c)",
    "literal": "Literal law (22)",
}
#: the disturbed condition: additive velocity disturbance l(t) (m/s) and autopilot Δη (1/s)
DISTURBED: dict[str, Any] = {
    "disturbance.kind": "sinusoidal",
    "disturbance.amplitude": [1.0, 1.0, 0.5],
    "disturbance.frequency_hz": 0.1,
    "autopilot.delta_eta_range": [0.2, 2.0, 2.0],
}
#: hysteresis bands of the oscillation counts
ERROR_BAND_M = 0.01  # position error reversals (m)
PITCH_BAND_RAD = 0.001  # pitch error reversals (rad)
ACTOR_BAND_SHARE = 0.01  # actor-output reversals, share of its peak
ACTOR_CONV_SHARE = 0.02  # actor-output convergence: stays below this share of its peak


@dataclass(frozen=True)
class StudyPlan:
    """Sizes of the study. `full()` is the committed report; `quick()` is for tests."""

    quick: bool
    duration: float
    seeds: tuple[int, ...]
    tune_seeds: tuple[int, ...]
    c_grid: tuple[float, ...]
    seed_log_every: int = 5
    gain_log_every: int = 5
    initial_fraction: float = 0.9
    disturbed: dict[str, Any] = field(default_factory=lambda: dict(DISTURBED))

    @classmethod
    def full(cls) -> "StudyPlan":
        return cls(
            quick=False,
            duration=60.0,
            seeds=tuple(range(1, 41)),
            tune_seeds=tuple(range(1001, 1009)),
            c_grid=(0.05, 0.1, 0.2, 0.4, 0.8, 1.6, 3.2),
        )

    @classmethod
    def quick_plan(cls) -> "StudyPlan":
        return cls(
            quick=True,
            duration=10.0,
            seeds=(1, 2, 3),
            tune_seeds=(1001, 1002),
            c_grid=(0.1, 0.4, 1.6),
        )

    def describe(self) -> dict[str, Any]:
        return {
            "quick": self.quick,
            "duration_s": self.duration,
            "n_seeds": len(self.seeds),
            "seeds": list(self.seeds),
            "tune_seeds": list(self.tune_seeds),
            "c_grid": list(self.c_grid),
            "initial_error_fraction": self.initial_fraction,
            "seed_log_every": self.seed_log_every,
            "gain_log_every": self.gain_log_every,
            "disturbed_overrides": self.disturbed,
        }


def base(plan: StudyPlan, extra: dict[str, Any] | None = None) -> Scenario:
    """The paper scenario at the study's horizon, with overrides."""
    ov: dict[str, Any] = {"sim.duration": plan.duration}
    ov.update(extra or {})
    return load_scenario("paper", overrides=ov)


def seeded_errors(sc: Scenario, seed: int, fraction: float) -> np.ndarray:
    """(M, 3) initial errors uniform in ±fraction·μ₀ from default_rng(seed)."""
    m = sc.followers.count()
    mu0 = sc.funnel.mu0
    mu = np.array([mu0] * 3 if isinstance(mu0, float | int) else mu0, dtype=float)
    rng = np.random.default_rng(seed)
    return rng.uniform(-1.0, 1.0, size=(m, 3)) * fraction * mu


def seeded_overrides(plan: StudyPlan, seed: int) -> dict[str, Any]:
    sc = base(plan)
    err = seeded_errors(sc, seed, plan.initial_fraction)
    ov: dict[str, Any] = {
        "sim.seed": seed,
        "followers.initial_error_fraction": plan.initial_fraction,
    }
    for i, row in enumerate(err):
        ov[f"followers.uavs.{i}.initial_error"] = [float(x) for x in row]
    return ov


def config_overrides(name: str, c_tuned: float | None) -> dict[str, Any]:
    ov: dict[str, Any] = {"controller.kind": CONFIGS[name]}
    if name == "no-ppc-tuned":
        if c_tuned is None:
            raise ValueError("no-ppc-tuned needs the tuned c")
        ov["controller.c"] = c_tuned
    return ov


def gain_overrides(k_c: float, k_a: float) -> dict[str, Any]:
    return {
        "controller.k_c": k_c,
        "controller.k_a": k_a,
        "controller.allow_gain_violation": not ms.gain_condition(k_c, k_a),
    }


# ---------------------------------------------------------------- per-run summaries


def summary(res: Result) -> dict[str, Any]:
    """The numbers of one run the study uses (from metrics, no time series needed)."""
    m = res.metrics
    sc = res.scenario
    out: dict[str, Any] = {
        k: ms.finite(m[k])
        for k in (
            "mse",
            "rmse",
            "mae",
            "steady_mse",
            "steady_rmse",
            "steady_mae",
            "max_funnel_ratio",
            "control_energy",
            "cost_integral",
            "convergence_time_s",
            "min_separation_m",
        )
    }
    out["funnel_violations"] = int(m["funnel_violations"])
    out["diverged"] = bool(m["diverged"])
    out["cost_J"] = ms.quadratic_cost(m, sc.followers.count(), sc.sim.dt)
    out["candidates"] = ms.candidate_values(m)
    return out


def error_oscillation(res: Result) -> dict[str, float]:
    """Reversal counts and overshoot of the position errors and the pitch error.

    err_reversals: mean over UAVs and axes of the slope reversals of ω_k (band ERROR_BAND_M);
    err_overshoot: mean over UAVs and axes of the excursion past zero against the sign of
    ω_k(0) (m); pitch_reversals: mean over UAVs of the reversals of Δθ (band
    PITCH_BAND_RAD); initial_rms: RMS of ω(0) over UAVs and axes (m); t_worst_ratio: the
    logged sample time of the largest |ω_k|/ζ_k (s).
    """
    ok = res.valid
    q = np.stack(
        [np.abs(res.series(f"omega_{a}")[ok]) / res.series(f"zeta_{a}")[ok] for a in "xyz"]
    )
    t_worst = float(res.t[ok][np.unravel_index(np.nanargmax(q), q.shape)[1]])
    rev: list[int] = []
    ovs: list[float] = []
    w0: list[float] = []
    for ax in "xyz":
        w = res.series(f"omega_{ax}")[ok]
        w0.extend(float(x) for x in w[0])
        for i in range(w.shape[1]):
            rev.append(ms.turning_points(w[:, i], ERROR_BAND_M))
            ovs.append(ms.overshoot(w[:, i], relative=False))
    dth = res.attitude_errors()["dtheta"][ok]
    prev = [ms.turning_points(dth[:, i], PITCH_BAND_RAD) for i in range(dth.shape[1])]
    return {
        "err_reversals": float(np.mean(rev)),
        "err_overshoot": float(np.mean(ovs)),
        "pitch_reversals": float(np.mean(prev)),
        "initial_rms": float(np.sqrt(np.mean(np.square(w0)))),
        "t_worst_ratio": t_worst,
    }


def actor_learning(res: Result) -> dict[str, Any]:
    """Convergence time and oscillation of the actor output ‖χ̂_aᵀφ‖ (Table 2 measures).

    convergence_time_s: the slowest UAV's time after which the output stays below
    ACTOR_CONV_SHARE of its peak (None if some UAV never settles); reversals: mean over
    UAVs of its slope reversals (band ACTOR_BAND_SHARE of the peak); weight_overshoot: mean
    over UAVs and nodes of the actor weights' excursion past zero relative to their start.
    """
    ok = res.valid
    t = res.t[ok]
    y = res.series("actor_out_norm")[ok]
    conv, rev = [], []
    for i in range(y.shape[1]):
        conv.append(ms.convergence_time(t, y[:, i], ACTOR_CONV_SHARE))
        peak = float(np.nanmax(y[:, i])) if len(y) else 0.0
        rev.append(ms.turning_points(y[:, i], ACTOR_BAND_SHARE * peak))
    ovs: list[float] = []
    for j in range(res.nodes):
        w = res.series(f"wa_{j + 1}")[ok]
        ovs.extend(ms.overshoot(w[:, i]) for i in range(w.shape[1]))
    slowest = None if any(c is None for c in conv) else max(c for c in conv if c is not None)
    return {
        "convergence_time_s": slowest,
        "per_uav_convergence_s": conv,
        "reversals": float(np.mean(rev)),
        "per_uav_reversals": rev,
        "weight_overshoot": float(np.mean(ovs)),
    }


def learning_and_costs(res: Result) -> dict[str, Any]:
    """Weight norms and cost V over the run, per UAV (claims on Figs 5 and 6).

    *_ratio: final over initial value; actor_out final/peak; cost_max_rise: the largest
    rise of V above its running minimum, relative to V(0); cost_nonincreasing: share of
    steps where V does not increase.
    """
    ok = res.valid
    out: dict[str, Any] = {}
    for name in ("actor_norm", "critic_norm", "psi_hat"):
        s = res.series(name)[ok]
        out[f"{name}_initial"] = [float(v) for v in s[0]]
        out[f"{name}_final"] = [float(v) for v in s[-1]]
        out[f"{name}_peak"] = [float(v) for v in np.nanmax(s, axis=0)]
    out["actor_ratio"] = [
        f / i if i > 0 else None
        for f, i in zip(out["actor_norm_final"], out["actor_norm_initial"], strict=True)
    ]
    out["critic_ratio"] = [
        f / i if i > 0 else None
        for f, i in zip(out["critic_norm_final"], out["critic_norm_initial"], strict=True)
    ]
    y = res.series("actor_out_norm")[ok]
    peak = np.nanmax(y, axis=0)
    out["actor_out_final_over_peak"] = [
        float(f / p) if p > 0 else 0.0 for f, p in zip(y[-1], peak, strict=True)
    ]
    v = res.series("cost_V")[ok]
    v0 = v[0]
    runmin = np.minimum.accumulate(v, axis=0)
    out["cost_initial"] = [float(x) for x in v0]
    out["cost_final"] = [float(x) for x in v[-1]]
    out["cost_ratio"] = [float(f / i) if i > 0 else None for f, i in zip(v[-1], v0, strict=True)]
    out["cost_max_rise"] = [
        float(r / i) if i > 0 else None for r, i in zip((v - runmin).max(axis=0), v0, strict=True)
    ]
    dv = np.diff(v, axis=0)
    out["cost_nonincreasing"] = [float(x) for x in (dv <= 1e-12 * np.abs(v0)).mean(axis=0)]
    return out


def rms_curve(res: Result) -> tuple[np.ndarray, np.ndarray]:
    """t and the RMS over UAVs and axes of ω(t) (m), for Fig. 9."""
    w = np.stack([res.series(f"omega_{ax}") for ax in "xyz"], axis=0)
    return res.t, np.sqrt(np.nanmean(w**2, axis=(0, 2)))


# ---------------------------------------------------------------- running


@dataclass
class StudyData:
    """Everything the report is written from: results (JSON-able) and kept Results."""

    results: dict[str, Any]
    nominal: dict[str, Result]
    gains: dict[str, Result]
    curves: dict[str, dict[str, np.ndarray]]  # config → t, mean, lo, hi of RMS ω over seeds
    scenarios: dict[str, Scenario]
    seed_metrics: dict[str, list[dict[str, Any]]]


Progress = Callable[[str], None]


def _resolve_all(items: list[tuple[str, dict[str, Any]]]) -> list[Resolved]:
    return [resolve(load_scenario("paper", overrides=ov)) for _, ov in items]


def _tune(plan: StudyPlan) -> dict[str, Any]:
    items = []
    for kind in ("no-ppc", "ppc-rl"):
        for c in plan.c_grid:
            for s in plan.tune_seeds:
                ov = {
                    "sim.duration": plan.duration,
                    **seeded_overrides(plan, s),
                    "controller.kind": kind,
                    "controller.c": c,
                }
                items.append((f"{kind}|{c}|{s}", ov))
    res = simulate_runs(_resolve_all(items), log_every=0)
    table: dict[str, list[dict[str, Any]]] = {"no-ppc": [], "ppc-rl": []}
    for kind in table:
        for c in plan.c_grid:
            rs = [
                summary(r)
                for (k, _), r in zip(items, res, strict=True)
                if k.startswith(f"{kind}|{c}|")
            ]
            js = [r["cost_J"] for r in rs]
            table[kind].append(
                {
                    "c": c,
                    "cost_J": ms.stats(js)["mean"] if all(j is not None for j in js) else None,
                    "mse": ms.stats(r["mse"] for r in rs)["mean"],
                    "control_energy": ms.stats(r["control_energy"] for r in rs)["mean"],
                    "violating_runs": sum(r["funnel_violations"] > 0 for r in rs),
                    "diverged_runs": sum(r["diverged"] for r in rs),
                }
            )
    best: dict[str, float] = {}
    for kind, rows in table.items():
        ok = [r for r in rows if r["cost_J"] is not None]
        best[kind] = min(ok, key=lambda r: r["cost_J"])["c"] if ok else plan.c_grid[0]
    return {
        "objective": "J = Σ_UAVs ∫ (ωᵀω + UᵀU) dt, mean over the tuning seeds",
        "grid": table,
        "best_c": best,
        "c_tuned": best["no-ppc"],
    }


def _ordering(per: dict[str, list[dict[str, Any]]], nopp: str) -> dict[str, Any]:
    """How often PPC-RL < No-RL < No-PPC holds, per candidate statistic."""
    out: dict[str, Any] = {}
    n = len(per["ppc-rl"])
    for key, _, _, _ in ms.CANDIDATES:
        for m in ("mse", "mae"):
            count = 0
            part = {"ppc_lt_norl": 0, "norl_lt_noppc": 0, "ppc_lt_noppc": 0}
            for a, b, c in zip(per["ppc-rl"], per["no-rl"], per[nopp], strict=True):
                va, vb, vc = (x["candidates"][key][m] for x in (a, b, c))
                if None in (va, vb, vc):
                    continue
                count += va < vb < vc
                part["ppc_lt_norl"] += va < vb
                part["norl_lt_noppc"] += vb < vc
                part["ppc_lt_noppc"] += va < vc
            out[f"{key}.{m}"] = {"holds": count, "n": n, "share": count / n if n else None, **part}
    return out


def _seed_block(
    plan: StudyPlan, c_tuned: float, extra: dict[str, Any], curves: bool, progress: Progress
) -> tuple[dict[str, Any], dict[str, list[dict[str, Any]]], dict[str, dict[str, np.ndarray]]]:
    per: dict[str, list[dict[str, Any]]] = {n: [] for n in CONFIGS}
    rms: dict[str, list[np.ndarray]] = {n: [] for n in CONFIGS}
    t = np.zeros(0)
    for name in CONFIGS:  # one batch per configuration keeps the logs small
        items = [
            {
                "sim.duration": plan.duration,
                **seeded_overrides(plan, s),
                **extra,
                **config_overrides(name, c_tuned),
            }
            for s in plan.seeds
        ]
        runs = [resolve(load_scenario("paper", overrides=ov)) for ov in items]
        for ov, r in zip(items, simulate_runs(runs, log_every=plan.seed_log_every), strict=True):
            row = summary(r)
            row.update(error_oscillation(r))
            row["seed"] = int(ov["sim.seed"])
            per[name].append(row)
            if curves:
                t, y = rms_curve(r)
                rms[name].append(y)
    progress(f"seeds ({'disturbed' if extra else 'clean'}): {len(CONFIGS) * len(plan.seeds)} runs")
    stat_keys = (
        "mse",
        "rmse",
        "mae",
        "steady_mse",
        "steady_rmse",
        "steady_mae",
        "max_funnel_ratio",
        "funnel_violations",
        "control_energy",
        "cost_J",
        "convergence_time_s",
        "min_separation_m",
        "err_reversals",
        "err_overshoot",
        "pitch_reversals",
    )
    st: dict[str, Any] = {}
    for name, rows in per.items():
        st[name] = {k: ms.stats(r[k] for r in rows) for k in stat_keys}
        st[name]["candidates"] = {
            key: {
                m: ms.stats(r["candidates"][key][m] for r in rows) for m in ("mse", "rmse", "mae")
            }
            for key, _, _, _ in ms.CANDIDATES
        }
        st[name]["runs_with_violations"] = sum(r["funnel_violations"] > 0 for r in rows)
        st[name]["violation_time_s"] = ms.stats(
            r["t_worst_ratio"] for r in rows if r["funnel_violations"] > 0
        )
        st[name]["runs_not_converged"] = sum(r["convergence_time_s"] is None for r in rows)
        st[name]["diverged_runs"] = sum(r["diverged"] for r in rows)
    means = {
        n: {
            key: {m: st[n]["candidates"][key][m]["mean"] for m in ("mse", "rmse", "mae")}
            for key, _, _, _ in ms.CANDIDATES
        }
        for n in st
    }
    block = {
        "stats": st,
        "match": ms.match_candidates(means),
        "ordering": {
            "no-ppc": _ordering(per, "no-ppc"),
            "no-ppc-tuned": _ordering(per, "no-ppc-tuned"),
        },
    }
    cv: dict[str, dict[str, np.ndarray]] = {}
    if curves:
        for name, ys in rms.items():
            a = np.array(ys)
            cv[name] = {
                "t": t,
                "mean": np.nanmean(a, axis=0),
                "lo": np.nanpercentile(a, 10, axis=0),
                "hi": np.nanpercentile(a, 90, axis=0),
            }
    return block, per, cv


def _gains(plan: StudyPlan, progress: Progress) -> tuple[dict[str, Any], dict[str, Result]]:
    nominal_items = [
        (c["case"], {"sim.duration": plan.duration, **gain_overrides(c["k_c"], c["k_a"])})
        for c in ms.PAPER_TABLE2
    ]
    nom = simulate_runs(_resolve_all(nominal_items), log_every=1)
    cases = []
    kept: dict[str, Result] = {}
    for case, r in zip(ms.PAPER_TABLE2, nom, strict=True):
        name = case["case"]
        kept[name] = r
        learn = actor_learning(r)
        g = gain_overrides(case["k_c"], case["k_a"])
        items = [
            (name, {"sim.duration": plan.duration, **seeded_overrides(plan, s), **g})
            for s in plan.seeds
        ]
        rows, sums = [], []
        for x in simulate_runs(_resolve_all(items), log_every=plan.gain_log_every):
            rows.append(actor_learning(x))
            sums.append(summary(x))
        cases.append(
            {
                "case": name,
                "k_c": case["k_c"],
                "k_a": case["k_a"],
                "meets_condition_24": ms.gain_condition(case["k_c"], case["k_a"]),
                "paper_convergence_time_s": case["convergence_time_s"],
                "paper_oscillation": case["oscillation"],
                "nominal": {
                    **learn,
                    **{
                        k: summary(r)[k]
                        for k in ("rmse", "max_funnel_ratio", "funnel_violations", "diverged")
                    },
                },
                "seeds": {
                    "convergence_time_s": ms.stats(x["convergence_time_s"] for x in rows),
                    "reversals": ms.stats(x["reversals"] for x in rows),
                    "weight_overshoot": ms.stats(x["weight_overshoot"] for x in rows),
                    "not_converged": sum(x["convergence_time_s"] is None for x in rows),
                    "runs_with_violations": sum(x["funnel_violations"] > 0 for x in sums),
                    "error_not_converged": sum(x["convergence_time_s"] is None for x in sums),
                    "diverged_runs": sum(x["diverged"] for x in sums),
                    "rmse": ms.stats(x["rmse"] for x in sums),
                },
            }
        )
    progress(f"gains: {len(ms.PAPER_TABLE2) * (1 + len(plan.seeds))} runs")
    for c in cases:
        c["oscillation_level"] = oscillation_level(
            c["nominal"]["reversals"], c["nominal"]["weight_overshoot"]
        )
    return {
        "cases": cases,
        "definitions": {
            "convergence_time": f"slowest UAV's time after which ‖χ̂_aᵀφ‖ stays below "
            f"{ACTOR_CONV_SHARE:.0%} of its peak",
            "reversals": f"slope sign reversals of ‖χ̂_aᵀφ‖ that move back by at least "
            f"{ACTOR_BAND_SHARE:.0%} of its peak, mean over UAVs",
            "weight_overshoot": "excursion of the actor weights past zero against their initial "
            "sign, relative to their initial value, mean over UAVs and nodes",
            "oscillation_level": "low: ≤ 2 reversals (the output's rise-then-decay and one "
            "settle) and weight overshoot < 10%; medium: ≤ 6 reversals and "
            "overshoot < 30%; high: otherwise",
        },
    }, kept


def oscillation_level(reversals: float, overshoot: float) -> str:
    """low / medium / high from the actor-output reversals and the weight overshoot."""
    if reversals <= 2.0 and overshoot < 0.10:
        return "low"
    if reversals <= 6.0 and overshoot < 0.30:
        return "medium"
    return "high"


def run_study(plan: StudyPlan, progress: Progress | None = None) -> StudyData:
    """Run every part of the study; return the results dict and the Results for figures."""
    say: Progress = progress or (lambda _msg: None)
    tuning = _tune(plan)
    c_tuned = float(tuning["c_tuned"])
    say(f"tuning: c* = {c_tuned:g} for No-PPC")
    scen = {
        name: load_scenario(
            "paper", overrides={"sim.duration": plan.duration, **config_overrides(name, c_tuned)}
        )
        for name in CONFIGS
    }
    nominal = dict(
        zip(CONFIGS, simulate_runs([resolve(scen[n]) for n in CONFIGS], log_every=1), strict=True)
    )
    say("nominal: 5 runs")
    nom_rows = {}
    for name, r in nominal.items():
        row = summary(r)
        row.update(error_oscillation(r))
        nom_rows[name] = row
    match = ms.match_candidates({n: nom_rows[n]["candidates"] for n in nom_rows})
    clean, clean_per, curves = _seed_block(plan, c_tuned, {}, True, say)
    dist, dist_per, _ = _seed_block(plan, c_tuned, plan.disturbed, False, say)
    gains, gain_runs = _gains(plan, say)
    topo = run_topology(plan.duration)
    say(f"topology: {len(TOPOLOGY_CASES)} runs over Fig. 1's graph")
    for name, case in zip([c["case"] for c in gains["cases"]], ms.PAPER_TABLE2, strict=True):
        scen[f"gain-{name}"] = load_scenario(
            "paper",
            overrides={"sim.duration": plan.duration, **gain_overrides(case["k_c"], case["k_a"])},
        )
    fun = scen["ppc-rl"].funnel
    n_runs = (
        2 * len(plan.c_grid) * len(plan.tune_seeds)
        + len(CONFIGS)
        + 2 * len(CONFIGS) * len(plan.seeds)
        + len(ms.PAPER_TABLE2) * (1 + len(plan.seeds))
        + len(TOPOLOGY_CASES)
    )
    results: dict[str, Any] = {
        "plan": {
            **plan.describe(),
            "mu0": fun.mu0,
            "mu_inf": fun.mu_inf,
            "rho": fun.rho,
            "runs": n_runs,
        },
        "configs": {
            n: {"label": LABELS[n], "kind": CONFIGS[n], "c": float(scen[n].controller.c)}
            for n in CONFIGS
        },
        "paper": {"citation": ms.CITATION, "table3": ms.PAPER_TABLE3, "table2": ms.PAPER_TABLE2},
        "tuning": tuning,
        "nominal": {
            "runs": nom_rows,
            "match": match,
            "learning": learning_and_costs(nominal["ppc-rl"]),
        },
        "seeds": {"clean": clean, "disturbed": dist},
        "table2": gains,
        "topology": topo,
        "definitions": {
            "err_reversals": f"slope reversals of each ω_k by ≥ {ERROR_BAND_M} m, mean over "
            "UAVs and axes",
            "err_overshoot": "excursion of ω_k past zero against its initial sign (m), mean "
            "over UAVs and axes",
            "pitch_reversals": f"slope reversals of Δθ by ≥ {PITCH_BAND_RAD} rad, mean over UAVs",
            "cost_J": "Σ_UAVs ∫ (ωᵀω + UᵀU) dt with raw ω (m) and U the commanded velocity "
            "minus the leader's (m/s)",
            "convergence_time_s": "earliest time after which every |ω_k| ≤ μ∞ (metrics)",
            "steady window": "the last sim.steady_fraction (20%) of the horizon",
        },
    }
    return StudyData(
        results=results,
        nominal=nominal,
        gains=gain_runs,
        curves=curves,
        scenarios=scen,
        seed_metrics={
            "clean": [dict(r, config=n) for n, rs in clean_per.items() for r in rs],
            "disturbed": [dict(r, config=n) for n, rs in dist_per.items() for r in rs],
        },
    )
