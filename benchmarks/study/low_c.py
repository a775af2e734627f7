"""The feedback gain c = 0.1 of the notes against seeded starts (docs/design.md, item 9).

    python benchmarks/study/low_c.py

PPC-RL and No-RL with c = 0.1 from 40 seeded initial errors inside 90% of the funnel
(the study's draw, `ppcrl.reproduce.study.seeded_overrides`), on two seed sets: the
study's 1–40 and 1001–1040. Prints, per set and controller, how many runs leave the funnel
and the worst |ω|/ζ. Deterministic: the same on any machine.
"""

import ppcrl
from ppcrl.engine.setup import resolve
from ppcrl.reproduce.study import StudyPlan, base, seeded_overrides


def main() -> None:
    plan = StudyPlan.full()
    for name, seeds in (("1–40", range(1, 41)), ("1001–1040", range(1001, 1041))):
        for kind in ("ppc-rl", "no-rl"):
            runs = [
                resolve(base(plan, {**seeded_overrides(plan, s), "controller.c": 0.1}), kind)
                for s in seeds
            ]
            res = ppcrl.simulate_runs(runs, log_every=0)
            left = sum(r.metrics["funnel_violations"] > 0 for r in res)
            worst = max(r.metrics["max_funnel_ratio"] for r in res)
            print(
                f"seeds {name}, {kind}, c = 0.1: {left} of 40 leave the funnel, worst {worst:.3f}"
            )


if __name__ == "__main__":
    main()
