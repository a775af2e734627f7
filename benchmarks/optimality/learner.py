"""Can the learning term earn its keep? Attempts measured against J* (docs/optimality.md).

Run: python benchmarks/optimality/learner.py [--seeds 20] [--episodes 5]

Every attempt flies the reproduction's study seeds (initial errors uniform in 90% of the
funnel, 60 s), clean and disturbed, and its formation J (the engine's cost_integral) is
set against J* of the same seed (`ppcrl.optimal.study.solved`: from the cache a
`ppcrl reproduce` filled, else solved here, ≈ 4 s of IPOPT per follower). Printed: the
median gap to J* per condition, in how many seeds the attempt beats PPC-RL as shipped, and
in how many it keeps the funnel. Attempts:

- `no-rl`: the law without the actor term (the yardstick's other end);
- `gains ×m`: the learning gains (k_c, k_a) = m × (0.8, 1.0) (condition (24) holds);
- `actor_w0 ×m`: the actor's initial weights times m;
- `episode n`: the same seed flown again with the actor and critic weights the previous
  episode ended with (each node's weights are one number per column; the columns stay
  equal in these runs, so the mean over columns the log keeps is each of them).
"""

import argparse
import statistics
from typing import Any

from ppcrl.engine.setup import resolve
from ppcrl.engine.simulate import simulate_runs
from ppcrl.optimal.study import solved
from ppcrl.reproduce.study import DISTURBED, StudyPlan, seeded_overrides
from ppcrl.scenario import load_scenario

#: the paper's per-UAV initial actor weights (scenarios/paper.toml)
ACTOR_W0 = ([0.45] * 7, [0.6] * 7, [0.7] * 7, [0.85] * 7)


def scenario(ov: dict[str, Any], extra: dict[str, Any]):
    return load_scenario("paper", overrides={**ov, **extra})


def fly(items: list[tuple[dict[str, Any], str]], log: bool = False) -> list[Any]:
    runs = [resolve(scenario(ov, {}), kind) for ov, kind in items]
    return simulate_runs(runs, log_every=6000 if log else 0)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--episodes", type=int, default=5)
    args = ap.parse_args()
    plan = StudyPlan.full()
    seeds = [seeded_overrides(plan, s) for s in plan.seeds[: args.seeds]]
    print("| condition | attempt | median gap to J* | beats PPC-RL | funnel held | n |")
    print("|---|---|--:|--:|--:|--:|")
    for cond, extra in (("clean", {}), ("disturbed", DISTURBED)):
        base = [{"sim.duration": plan.duration, **ov, **extra} for ov in seeds]
        star = [solved(scenario(ov, {}), ("ppc-rl",))["J_star"] for ov in base]
        attempts: dict[str, list[tuple[dict[str, Any], str]]] = {
            "ppc-rl (as shipped)": [(ov, "ppc-rl") for ov in base],
            "no-rl": [(ov, "no-rl") for ov in base],
        }
        for m in (2.0, 5.0, 10.0):
            attempts[f"gains ×{m:g}"] = [
                ({**ov, "controller.k_c": 0.8 * m, "controller.k_a": 1.0 * m}, "ppc-rl")
                for ov in base
            ]
        for m in (0.0, 2.0):
            attempts[f"actor_w0 ×{m:g}"] = [
                (
                    {
                        **ov,
                        **{
                            f"followers.uavs.{i}.actor_w0": [w * m for w in ACTOR_W0[i]]
                            for i in range(4)
                        },
                    },
                    "ppc-rl",
                )
                for ov in base
            ]
        results = {name: fly(items) for name, items in attempts.items()}
        # episodes: carry each run's final weights into the next
        ep = [dict(ov) for ov in base]
        for n in range(1, args.episodes + 1):
            res = fly([(ov, "ppc-rl") for ov in ep], log=True)
            if n > 1:
                results[f"episode {n}"] = res
            nxt = []
            for ov, r in zip(ep, res, strict=True):
                df = r.to_pandas()
                last = df[df.t == df.t.max()].sort_values("uav")
                edits = {}
                for i, (_, row) in enumerate(last.iterrows()):
                    edits[f"followers.uavs.{i}.actor_w0"] = [
                        float(row[f"wa_{j}"]) for j in range(1, 8)
                    ]
                    edits[f"followers.uavs.{i}.critic_w0"] = [
                        float(row[f"wc_{j}"]) for j in range(1, 8)
                    ]
                nxt.append({**ov, **edits})
            ep = nxt
        ship = [r.metrics["cost_integral"] for r in results["ppc-rl (as shipped)"]]
        for name, res in results.items():
            J = [r.metrics["cost_integral"] for r in res]
            gap = [100.0 * (j - s) / s for j, s in zip(J, star, strict=True)]
            beats = sum(j < b for j, b in zip(J, ship, strict=True))
            held = sum(r.metrics["funnel_violations"] == 0 for r in res)
            med = statistics.median(gap)
            print(f"| {cond} | {name} | {med:.1f}% | {beats} | {held} | {len(res)} |")


if __name__ == "__main__":
    main()
