"""The kind mpc's disturbance-estimate gains: docs/optimality.md's figures on them.

Run: python benchmarks/optimality/mpc_settings.py   (about 3 min on the 2-vCPU AMD VM)

Prints J (the engine's cost_integral) and the worst |ω|/ζ of MPC at several
(`disturbance_gain`, `disturbance_rate_gain`) settings and of PPC-RL:
- on 20 s of the reproduction's disturbed case (0.1 Hz sinusoidal l(t), Δη);
- on 10 s with raw position fixes of σ = 0.05 m (unchecked), with and without the
  Kalman filter.
Every figure is deterministic (same inputs, same IPOPT iterations).
"""

import ppcrl
from ppcrl.reproduce.study import DISTURBED
from ppcrl.scenario import load_scenario

NOISE = {"sensors.noise_sigma_m": 0.05, "navigation.check": False}
CASES = (
    ("disturbed, 20 s", {"sim.duration": 20.0, **DISTURBED}),
    ("σ 0.05 m, 10 s", {"sim.duration": 10.0, **NOISE}),
)
GAINS = ((0.3, 0.0), (0.7, 0.0), (0.7, 0.3))


def main() -> None:
    print("| case | controller | gains (d̂, ḋ̂) | J | worst ω/ζ |")
    print("|---|---|---|--:|--:|")
    for label, ov in CASES:
        runs = [("ppc-rl", None, ov)]
        runs += [("mpc", g, ov) for g in GAINS]
        if "sensors.noise_sigma_m" in ov:
            runs.append(("mpc", GAINS[-1], {**ov, "navigation.estimator": "kalman"}))
        for kind, g, sets in runs:
            extra = (
                {}
                if g is None
                else {
                    "controller.mpc.disturbance_gain": g[0],
                    "controller.mpc.disturbance_rate_gain": g[1],
                }
            )
            m = ppcrl.simulate(load_scenario("paper", overrides={**sets, **extra}), kind).metrics
            kalman = " (Kalman)" if sets.get("navigation.estimator") == "kalman" else ""
            gains = "—" if g is None else f"{g[0]:g}, {g[1]:g}"
            print(
                f"| {label}{kalman} | {kind} | {gains} | {m['cost_integral']:.4g} "
                f"| {m['max_funnel_ratio']:.3g} |"
            )


if __name__ == "__main__":
    main()
