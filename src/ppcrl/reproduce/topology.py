"""The paper scenario flown over its communication graph (Fig. 1) against leader-to-all.

Fig. 1 draws a graph the paper's equations never use (docs/design.md, departures 11 and 17);
`scenarios/paper.toml` carries ppcrl's reading of it. Here the nominal runs are flown again
with `communication.information = "neighbours"`: each controller with neighbours' own
velocities (the default), and PPC-RL also with the neighbours' estimates of the leader's
velocity. The report compares them with the leader-information nominal runs
(`ppcrl.reproduce.report`).
"""

from typing import Any

from ppcrl.engine.setup import resolve
from ppcrl.engine.simulate import simulate_runs
from ppcrl.reproduce import measures as ms
from ppcrl.result import Result
from ppcrl.scenario import load_scenario

#: (name, controller kind, what a neighbour's message carries as velocity)
CASES = (
    ("ppc-rl", "ppc-rl", "own"),
    ("no-rl", "no-rl", "own"),
    ("no-ppc", "no-ppc", "own"),
    ("ppc-rl-estimate", "ppc-rl", "estimate"),
)
KEYS = (
    "rmse",
    "max_funnel_ratio",
    "max_funnel_ratio_measured",
    "funnel_violations",
    "control_energy",
    "convergence_time_s",
)


def row(res: Result) -> dict[str, Any]:
    """The numbers of one run this section shows."""
    return {k: ms.finite(res.metrics[k]) for k in KEYS}


def run_topology(duration: float) -> dict[str, Any]:
    """The neighbour-information runs of the paper scenario (`CASES`) over `duration` s:
    {"edges": the graph, "runs": {name: row}}."""
    scen = [
        load_scenario(
            "paper",
            overrides={
                "sim.duration": duration,
                "controller.kind": kind,
                "communication.information": "neighbours",
                "communication.velocity": velocity,
            },
        )
        for _, kind, velocity in CASES
    ]
    results = simulate_runs([resolve(sc) for sc in scen])
    return {
        "edges": scen[0].communication.edges,
        "runs": {name: row(r) for (name, _, _), r in zip(CASES, results, strict=True)},
        "velocity": {name: velocity for name, _, velocity in CASES},
    }
