"""A formation of the jsbsim wheel's J3Cub, with and without its speed authority given to
the law: docs/plants.md. Run: python benchmarks/plants/j3cub.py (about a minute).
Four J3Cubs in a vee 40 m apart behind a 25 m/s leader, 60 s, errors drawn inside 50% of
ζ(0), μ∞ 2 m, ρ auto, η the fitted (0.4, 0.6, 1.46); seeds 0–4, ppc-rl."""

import numpy as np

import ppcrl

BASE = {
    "plant.aircraft": "J3Cub",
    "autopilot.eta": [0.4, 0.6, 1.46],
    "followers.pattern": {"kind": "vee", "count": 4, "spacing": 40.0},
    "followers.initial_error_fraction": 0.5,
    "funnel.mu_inf": 2.0,
    "funnel.rho": "auto",
}


def main() -> None:
    print("| law's model | runs | violating runs | worst |ω|/ζ | steady RMSE (m) | ρ (1/s) |")
    print("|---|--:|--:|--:|--:|--:|")
    for label, extra in (
        ("no speed limit", {}),
        ("plant.accel_max = 0.5", {"plant.accel_max": 0.5}),
    ):
        scs = [
            ppcrl.load_scenario(
                "paper-6dof", {**BASE, **extra, "sim.seed": s}, unset=["followers.uavs"]
            )
            for s in range(5)
        ]
        ms = [r.metrics for r in ppcrl.simulate_runs(scs)]
        bad = sum(m["funnel_violations"] > 0 or m["diverged"] for m in ms)
        print(
            f"| {label} | {len(ms)} | {bad} | {max(m['max_funnel_ratio'] for m in ms):.3g} | "
            f"{np.mean([m['steady_rmse'] for m in ms]):.3g} | "
            f"{np.mean([m['funnel_rho'] for m in ms]):.3g} |"
        )


if __name__ == "__main__":
    main()
