"""The optimality section of `ppcrl reproduce`: J* and each variant's gap on the paper
scenario (two starts per follower) and on the study's seeds, clean and disturbed (at most
`MAX_SEEDS`, one start); and the peer, the kind mpc (`ppcrl.optimal.mpc`), on the paper
scenario clean and disturbed and on the first `MPC_SEEDS` seeds of each condition: its J
and gap on the same J*, accuracy, energy, funnel and compute per step beside PPC-RL's.

Each scenario's answer is cached in the user's cache folder
(``$XDG_CACHE_HOME/ppcrl/optimal/<digest>.json``) under a digest of its fields (all but
`controller.mpc`, `problem_text`), the variants, the starts and `VERSION`, so a second
reproduction reuses the solves; change any of them (a new schema field included) and it
solves again. The kind mpc's runs are cached the same way, under the full TOML.
"""

import hashlib
import json
import statistics
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ppcrl._cache_dir import cache_root
from ppcrl.atomic import write_bytes
from ppcrl.optimal.gap import VARIANTS, gaps, to_dict
from ppcrl.scenario import load_scenario, scenario_toml
from ppcrl.scenario.schema import Scenario

#: bump when the problem, the solver's settings or the record change
VERSION = 1
MAX_SEEDS = 20
#: the seeds of each condition the kind mpc flies (a 60 s mpc run costs 20–60 s here)
MPC_SEEDS = 5
#: bump when the kind mpc or what is recorded of it changes
MPC_VERSION = 2
#: what the peer section records of a run (and the kind mpc's solves)
PEER_METRICS = ("cost_integral", "rmse", "steady_rmse", "max_funnel_ratio", "control_energy")
COST = (
    "J = Σ_k dt (Σ_a e_a² + ‖V*(u_k) − V_r‖²), e = ln((ζ+ω)/(ζ−ω)) the funnel transform of "
    "the true position error, V* the commanded velocity, V_r the leader's: the engine's "
    "cost_integral of the PPC variants, every variant's trajectory costed on it"
)


def cache_dir() -> Path:
    """Where the solves are cached."""
    return cache_root() / "ppcrl" / "optimal"


def problem_text(sc: Scenario) -> str:
    """What the optimum of a scenario depends on, as text: every field but the kind mpc's
    settings (`controller.mpc`), so tuning the peer does not re-solve J*."""
    fields = sc.model_dump(exclude={"controller": {"mpc"}})
    return json.dumps(fields, sort_keys=True, default=str)


def solved(sc: Scenario, starts: tuple[str, ...]) -> dict[str, Any]:
    """`to_dict(gaps(sc, starts=starts))`, from the cache when it holds it."""
    key = f"{VERSION}\n{VARIANTS}\n{starts}\n{problem_text(sc)}".encode()
    path = cache_dir() / f"{hashlib.sha256(key).hexdigest()[:32]}.json"
    if path.is_file():
        return json.loads(path.read_text(encoding="utf-8"))
    out = to_dict(gaps(sc, starts=starts))
    path.parent.mkdir(parents=True, exist_ok=True)
    write_bytes(path, (json.dumps(out) + "\n").encode())
    return out


def peer(sc: Scenario) -> dict[str, Any]:
    """The kind mpc and PPC-RL on one scenario: `PEER_METRICS` of each, the kind mpc's
    solves, fallbacks, IPOPT endings and compute (measured when first run: the cache keeps
    it, with the host it came from), from the cache when it holds it."""
    import os

    from ppcrl.bench.harness import cpu_model
    from ppcrl.engine.simulate import simulate

    key = f"mpc {MPC_VERSION}\n{scenario_toml(sc)}".encode()
    path = cache_dir() / f"mpc-{hashlib.sha256(key).hexdigest()[:32]}.json"
    if path.is_file():
        return json.loads(path.read_text(encoding="utf-8"))
    out: dict[str, Any] = {}
    for kind in ("mpc", "ppc-rl"):
        m = simulate(sc, controller=kind, log_every=0).metrics
        out[kind] = {k: m[k] for k in PEER_METRICS}
        out[kind]["J_per_uav"] = [u["cost_integral"] for u in m["per_uav"]]
        if kind == "mpc":
            out[kind]["solver"] = m["mpc"]
    out["host"] = f"{cpu_model()}, {os.cpu_count()} CPUs"
    path.parent.mkdir(parents=True, exist_ok=True)
    write_bytes(path, (json.dumps(out) + "\n").encode())
    return out


def with_gap(p: dict[str, Any], solved_: dict[str, Any]) -> dict[str, Any]:
    """`peer`'s record with each kind's formation gap (%) to that scenario's J*."""
    star = solved_["J_star"]
    return {
        **p,
        "J_star": star,
        "gap_percent": {
            k: 100.0 * (p[k]["cost_integral"] - star) / star for k in ("mpc", "ppc-rl")
        },
    }


def optimality(
    duration: float,
    seeds: list[dict[str, Any]],
    disturbed: dict[str, Any],
    say: Callable[[str], None] = lambda s: None,
) -> dict[str, Any]:
    """The section's numbers.

    Parameters
    ----------
    duration : float
        The study's horizon (s).
    seeds : list of dict
        Each seed's overrides (the study's initial errors and `sim.seed`).
    disturbed : dict
        The overrides of the disturbed condition.
    """
    base = {"sim.duration": duration}
    out: dict[str, Any] = {"cost": COST, "variants": list(VARIANTS)}
    out["paper"] = solved(load_scenario("paper", overrides=base), ("ppc-rl", "no-rl"))
    say("optimality: the paper scenario")
    for cond, extra in (("clean", {}), ("disturbed", disturbed)):
        rows = [
            solved(load_scenario("paper", overrides={**base, **ov, **extra}), ("ppc-rl",))
            for ov in seeds[:MAX_SEEDS]
        ]
        out[cond] = {"seeds": rows, "summary": summary(rows)}
        say(f"optimality: {len(rows)} seeds, {cond}")
    peers: dict[str, Any] = {}
    for cond, extra in (("clean", {}), ("disturbed", disturbed)):
        nominal = load_scenario("paper", overrides={**base, **extra})
        star = out["paper"] if cond == "clean" else solved(nominal, ("ppc-rl",))
        runs = [with_gap(peer(nominal), star)]
        for ov, row in zip(seeds[:MPC_SEEDS], out[cond]["seeds"], strict=False):
            runs.append(
                with_gap(peer(load_scenario("paper", overrides={**base, **ov, **extra})), row)
            )
        peers[cond] = {"runs": runs, "summary": peer_summary(runs)}
        say(f"optimality: the kind mpc, {cond} (paper and {len(runs) - 1} seeds)")
    out["mpc"] = {"seeds": MPC_SEEDS, **peers}
    return out


def peer_summary(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """Medians over the runs of each kind's gap and metrics; the kind mpc's fallbacks,
    solves, worst max ratio and median compute per step."""
    out: dict[str, Any] = {"n": len(runs)}
    for k in ("mpc", "ppc-rl"):
        out[k] = {"gap_percent": statistics.median(r["gap_percent"][k] for r in runs)}
        for m in PEER_METRICS:
            out[k][m] = statistics.median(r[k][m] for r in runs)
        out[k]["worst_max_funnel_ratio"] = max(r[k]["max_funnel_ratio"] for r in runs)
    sol = [r["mpc"]["solver"] for r in runs]
    out["mpc"]["solves"] = sum(s["solves"] for s in sol)
    out["mpc"]["fallbacks"] = sum(s["fallbacks"] for s in sol)
    out["mpc"]["compute_per_step_ms"] = statistics.median(s["compute"]["per_step_ms"] for s in sol)
    out["mpc_nearer"] = sum(r["gap_percent"]["mpc"] < r["gap_percent"]["ppc-rl"] for r in runs)
    return out


def summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Median, least and largest formation gap (%) per variant over the seeds; how often
    PPC-RL is nearer the optimum than No-RL; IPOPT's statuses and worst dual infeasibility."""
    gap = {
        v: [r["formation_gap_percent"][v] for r in rows] for v in rows[0]["formation_gap_percent"]
    }
    solves = [s for r in rows for f in r["followers"] for s in f["solves"]]
    statuses: dict[str, int] = {}
    for s in solves:
        statuses[s["status"]] = statuses.get(s["status"], 0) + 1
    return {
        "n": len(rows),
        "gap_percent": {
            v: {"median": statistics.median(g), "min": min(g), "max": max(g)}
            for v, g in gap.items()
        },
        "ppc_rl_nearer_than_no_rl": sum(
            r["formation_gap_percent"]["ppc-rl"] < r["formation_gap_percent"]["no-rl"] for r in rows
        ),
        "statuses": statuses,
        "solves": len(solves),
        "worst_dual_infeasibility": max(s["dual_infeasibility"] for s in solves),
    }
