"""`vee-6dof` made harder, on JSBSim and on the first-order model: docs/plants.md's table
"What the aircraft does not allow". Run: python benchmarks/plants/harder.py (a few
minutes). Seeds 0–9, ppc-rl; columns: violating runs, worst |ω|/ζ, mean steady RMSE (m),
plant events (stalls)."""

import numpy as np

import ppcrl

CASES = {
    "vee-6dof, μ∞ 1 m": {"funnel.mu_inf": 1.0},
    "vee-6dof, turn 6°/s, climb 5°": {
        "leader.segments.0.course_rate_deg_s": 6.0,
        "leader.segments.1.pitch_deg": 5.0,
    },
}


def main() -> None:
    print("| case | plant | violating runs | worst |ω|/ζ | steady RMSE (m) | events |")
    print("|---|---|--:|--:|--:|--:|")
    for label, sets in CASES.items():
        for plant in ("jsbsim", "first-order"):
            scs = [
                ppcrl.load_scenario("vee-6dof", {**sets, "sim.seed": s, "plant.kind": plant})
                for s in range(10)
            ]
            ms = [r.metrics for r in ppcrl.simulate_runs(scs)]
            bad = sum(m["funnel_violations"] > 0 or m["diverged"] for m in ms)
            worst = max(m["max_funnel_ratio"] for m in ms)
            steady = np.mean([m["steady_rmse"] for m in ms])
            events = sum(len(m.get("plant_events") or []) for m in ms)
            print(f"| {label} | {plant} | {bad} | {worst:.3g} | {steady:.3g} | {events} |")


if __name__ == "__main__":
    main()
