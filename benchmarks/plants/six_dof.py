"""The 6-DOF scenarios over 10 seeds, on JSBSim and on the first-order model: docs/plants.md.

Run: python benchmarks/plants/six_dof.py (a few minutes). `paper-6dof` with its listed
initial errors replaced by draws inside 75% of ζ(0) (its pattern reaches 75%; the listed
errors would make every seed the same run), `vee-6dof` as it is (its errors are drawn);
seeds 0–9, ppc-rl and no-ppc, on `plant.kind = "jsbsim"` and on the first-order model
with the same η (the aircraft's fitted rates) and bank limit.
"""

import time

import numpy as np

import ppcrl

CASES = {
    "paper-6dof": ({"followers.initial_error_fraction": 0.75}, ["followers.uavs.*.initial_error"]),
    "vee-6dof": ({}, []),
}


def main() -> None:
    print(
        "| scenario | plant | controller | runs | violating runs | worst |ω|/ζ (max) | "
        "RMSE (m, mean) | steady RMSE (m, mean) | closest (m) | energy (mean) | events |"
    )
    print("|---|---|---|--:|--:|--:|--:|--:|--:|--:|--:|")
    for name, (sets, unset) in CASES.items():
        for plant in ("jsbsim", "first-order"):
            for kind in ("ppc-rl", "no-ppc"):
                t0 = time.perf_counter()
                scs = [
                    ppcrl.load_scenario(
                        name, {**sets, "sim.seed": s, "plant.kind": plant}, unset=unset
                    )
                    for s in range(10)
                ]
                ms = [
                    r.metrics
                    for r in ppcrl.simulate_runs(
                        [ppcrl.engine.setup.resolve(sc, kind) for sc in scs]
                    )
                ]
                bad = sum(m["funnel_violations"] > 0 or m["diverged"] for m in ms)
                ev = sum(len(m.get("plant_events") or []) for m in ms)
                print(
                    f"| {name} | {plant} | {kind} | {len(ms)} | {bad} | "
                    f"{max(m['max_funnel_ratio'] for m in ms):.3f} | "
                    f"{np.mean([m['rmse'] for m in ms]):.3g} | "
                    f"{np.mean([m['steady_rmse'] for m in ms]):.3g} | "
                    f"{min(m['min_separation_m'] for m in ms):.2f} | "
                    f"{np.mean([m['control_energy'] for m in ms]):.4g} | {ev} |",
                    flush=True,
                )
                _ = time.perf_counter() - t0


if __name__ == "__main__":
    main()
