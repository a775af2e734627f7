"""A chain of followers with neighbour information: cost per follower-step against leader
information, and how the error grows along the chain (string stability, measured).

    python benchmarks/neighbours/bench_chain.py [--count 1000] [--repeats 3] [--duration 30]
        [--separation-every 1]

The formation: `vee-manoeuvre`'s aircraft and 20 m/s leader flying straight, a line of
`--count` followers 10 m apart (world frame), initial errors drawn inside 50% of ζ(0), no
disturbance. Each case runs once to compile, then `--repeats` times; the wall time of
`ppcrl.simulate` (no time series) gives ns per follower-step, median of the repeats, and
the ratio to leader information measured in the same process. String stability: per UAV
k, the largest ratio |ω|/ζ of the error its controller saw (the consensus error with
neighbours), of the true error to the leader's slot, and its RMSE, at k = 1, 10, 100, …
Prints the CPU model: the figures depend on the machine.
"""

import argparse
import statistics
import time

import numpy as np

import ppcrl
from ppcrl.bench.harness import cpu_model

CASES = {
    "leader information": {},
    "neighbours, chain, own velocity": {
        "communication.information": "neighbours",
        "communication.velocity": "own",
    },
    "neighbours, chain, leader-velocity estimate": {
        "communication.information": "neighbours",
        "communication.velocity": "estimate",
    },
    "neighbours, binary tree, own velocity": {
        "communication.information": "neighbours",
        "communication.graph": "tree",
    },
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--count", type=int, default=1000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--duration", type=float, default=30.0)
    ap.add_argument(
        "--separation-every",
        type=int,
        default=1,
        help="steps between separation checks (their cost grows as the formation scatters)",
    )
    a = ap.parse_args()
    base = {
        "followers.pattern.count": a.count,
        "followers.pattern.kind": "line",
        "followers.pattern.spacing": 10.0,
        "followers.initial_error_fraction": 0.5,
        "communication.graph": "chain",
        "leader.segments": [],
        "disturbance.kind": "none",
        "sim.duration": a.duration,
        "sim.log_every": 0,
        "sim.separation_every": a.separation_every,
    }
    print(
        f"{cpu_model()}; {a.count} followers, {a.duration:g} s, separation every "
        f"{a.separation_every} steps, median of {a.repeats}"
    )
    ks = [k for k in (1, 10, 100, 1000, 10000) if k <= a.count]
    ref = None
    for name, case in CASES.items():
        sc = ppcrl.load_scenario("vee-manoeuvre", {**base, **case})
        r = ppcrl.simulate(sc)
        walls = []
        for _ in range(a.repeats):
            t0 = time.perf_counter()
            r = ppcrl.simulate(sc)
            walls.append(time.perf_counter() - t0)
        wall = statistics.median(walls)
        ns = wall / (a.count * r.resolved.steps) * 1e9
        ref = ref or ns
        pu = r.metrics["per_uav"]
        seen = np.array([u["max_funnel_ratio_measured"] for u in pu])
        true = np.array([u["max_funnel_ratio"] for u in pu])
        rmse = np.array([u["rmse"] for u in pu])
        print(f"\n{name}: {ns:.0f} ns per follower-step ({ns / ref:.2f}× leader information)")
        print(
            f"  diverged: {r.metrics['diverged']}; closest approach "
            f"{r.metrics['min_separation_m']:.3g} m"
        )
        print("  UAV k            " + "".join(f"{k:>10d}" for k in ks))
        for label, v in (
            ("max |ω|/ζ seen", seen),
            ("max |ω|/ζ true", true),
            ("RMSE true (m)", rmse),
        ):
            print(f"  {label:16s} " + "".join(f"{v[k - 1]:10.3g}" for k in ks))


if __name__ == "__main__":
    main()
