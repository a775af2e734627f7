"""The limits-aware law against the law that ignores the limits: docs/limits.md's table.

Run: python benchmarks/limits/law.py (about a minute). `paper` (its error pattern at 90% of
ζ(0), 60 s) and `vee-manoeuvre` under each limit, with `controller.limits` "aware" (the
default) and "ignore"; the funnel check is off so that both laws fly every setting.
"""

import ppcrl

CASES = {
    "no limits": {},
    "plant 2 m/s², bank 35°": {"plant.accel_max": 2.0, "plant.bank_max_deg": 35.0},
    "plant 1 m/s², bank 25°": {"plant.accel_max": 1.0, "plant.bank_max_deg": 25.0},
    "v* rate 5 m/s²": {"actuators.speed_rate": 5.0},
    "v* rate 2 m/s²": {"actuators.speed_rate": 2.0},
    "v* rate 1 m/s²": {"actuators.speed_rate": 1.0},
    "ψ* rate 0.5°/s": {"actuators.course_rate_deg_s": 0.5},
}


def main() -> None:
    print("| scenario | limits | law | violating samples | worst |ω|/ζ | steady RMSE (m) |")
    print("|---|---|---|--:|--:|--:|")
    for name in ("paper", "vee-manoeuvre"):
        for label, over in CASES.items():
            for law in ("aware", "ignore"):
                sets = {**over, "controller.limits": law, "funnel.check_feasibility": False}
                m = ppcrl.simulate(ppcrl.load_scenario(name, sets), log_every=0).metrics
                print(
                    f"| {name} | {label} | {law} | {m['funnel_violations']} | "
                    f"{m['max_funnel_ratio']:.3g} | {m['steady_rmse']:.3g} |"
                )


if __name__ == "__main__":
    main()
