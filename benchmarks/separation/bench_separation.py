"""Exact separation on large formations: its cost, and the exact answer.

    python benchmarks/separation/bench_separation.py [--followers 1024] [--duration 30]

A grid formation behind the vee-manoeuvre leader (turns and climbs), logging off, run with
the separation checked every step and every 3000 steps (median of 3 wall times each);
then a shorter run logged every step, whose minimum separation is compared with a brute
force over every pair of the logged positions.
"""

import argparse
import statistics
import sys

import numpy as np


def _scenario(followers: int, duration: float, every: int):  # type: ignore[no-untyped-def]
    import ppcrl

    return ppcrl.load_scenario(
        "vee-manoeuvre",
        {
            "followers.pattern.kind": "grid",
            "followers.pattern.count": followers,
            "disturbance.kind": "none",
            "sim.duration": duration,
            "sim.separation_every": every,
            "sim.log_every": 0,
        },
    )


def main() -> int:
    a = argparse.ArgumentParser()
    a.add_argument("--followers", type=int, default=1024)
    a.add_argument("--duration", type=float, default=30.0)
    a.add_argument("--check-duration", type=float, default=5.0)
    args = a.parse_args()
    import ppcrl

    walls: dict[int, list[float]] = {1: [], 3000: []}
    ppcrl.simulate(_scenario(args.followers, 0.5, 1), log_every=0)  # compile
    for _ in range(3):
        for every in walls:
            res = ppcrl.simulate(_scenario(args.followers, args.duration, every), log_every=0)
            walls[every].append(res.metrics["wall_time_s"])
    m1, m3000 = statistics.median(walls[1]), statistics.median(walls[3000])
    print(f"{args.followers} followers, {args.duration:g} s, logging off (median of 3)")
    print(f"  separation every step:       {m1:.3f} s")
    print(f"  separation every 3000 steps: {m3000:.3f} s")
    print(f"  ratio: {m1 / m3000:.3f} (target ≤ 1.5)")
    res = ppcrl.simulate(_scenario(args.followers, args.check_duration, 1), log_every=1)
    pos = np.stack([res.series(c) for c in ("x", "y", "z")], axis=-1)  # (samples, M, 3)
    best = np.inf
    for k in range(pos.shape[0]):
        p = pos[k]
        d2 = ((p[:, None, :] - p[None, :, :]) ** 2).sum(-1)
        d2[np.diag_indices_from(d2)] = np.inf
        best = min(best, float(d2.min()))
    brute = float(np.sqrt(best))
    got = res.metrics["min_separation_m"]
    print(
        f"  {args.check_duration:g} s logged every step: min separation {got!r} m, "
        f"brute force over the logged positions {brute!r} m, equal: {got == brute}"
    )
    return 0 if got == brute else 1


if __name__ == "__main__":
    sys.exit(main())
