"""How many σ of navigation error the funnel must leave room for: docs/navigation.md's tables.

Run: python benchmarks/navigation/sigmas.py [runs per setting, default 200] (a few minutes).
The paper's formation with the disturbed study's l(t) (sinusoidal [1, 1, 0.5] m/s, 0.1 Hz),
initial errors drawn inside 90% of ζ(0), GNSS fixes at 10 Hz with white noise σ, through the
Kalman filter (`navigation.estimator = "kalman"`, started cold at the first fix, the harder
start) or raw at every step.

1. Is the filter honest? For each σ: its steady position σ (the covariance every UAV runs)
   against the RMS and the largest |ε| of the true estimate error ε = ω̂ − ω over the steady
   window, from logged runs (ω̂ = ζ tanh(e/2), the error the controller acted on).
2. How wide must μ∞ be? μ∞ = κ σ∞ for κ = 2 … 8 (the check off), ppc-rl over `runs`
   seeded runs per setting: runs that left the funnel and the worst |ω|/ζ.
"""

import sys

import numpy as np

import ppcrl
from ppcrl.engine import navigation

DISTURBED = {
    "disturbance.kind": "sinusoidal",
    "disturbance.amplitude": [1.0, 1.0, 0.5],
    "disturbance.frequency_hz": 0.1,
    "followers.initial_error_fraction": 0.9,
    "safety.min_separation_m": 0.0,  # σ = 2 m needs funnels wider than the paper's spacing
}
UNSET = ["followers.uavs.*.initial_error"]
SIGMAS = (0.02, 0.1, 0.5, 2.0)
KAPPAS = (2.0, 3.0, 4.0, 5.0, 6.0, 8.0)


def sensor(sigma: float, kalman: bool) -> dict:
    if kalman:
        return {
            "sensors.noise_sigma_m": sigma,
            "sensors.gnss_rate_hz": 10.0,
            "navigation.estimator": "kalman",
            "navigation.start": "first-fix",  # the harder start: the tables' runs
        }
    return {"sensors.noise_sigma_m": sigma}


def steady_sigma(sigma: float, kalman: bool) -> float:
    over = {**DISTURBED, **sensor(sigma, kalman), "navigation.check": False}
    sc = ppcrl.load_scenario("paper", over, unset=UNSET)
    s = navigation.error_sigma(sc, round(sc.sim.duration / sc.sim.dt))
    return float(s[len(s) // 2 :].max())


def honesty(sigma: float, kalman: bool, seeds: int = 8) -> tuple[float, float, float]:
    s_inf = steady_sigma(sigma, kalman)
    over = {
        **DISTURBED,
        **sensor(sigma, kalman),
        "funnel.mu_inf": 8.0 * s_inf + 0.2,
        "funnel.mu0": max(4.0, 8.0 * s_inf + 0.2),
        "navigation.check": False,
    }
    scs = [ppcrl.load_scenario("paper", {**over, "sim.seed": k}, unset=UNSET) for k in range(seeds)]
    errs = []
    for res in ppcrl.simulate_runs(scs, log_every=1):
        names = list(res.var_names)
        t = res.t
        steady = t >= 30.0
        for ax in "xyz":
            w = res.log[:, names.index(f"omega_{ax}"), :]
            z = res.log[:, names.index(f"zeta_{ax}"), :]
            e = res.log[:, names.index(f"e_{ax}"), :]
            errs.append((z * np.tanh(e / 2.0) - w)[steady])
    eps = np.concatenate([a.ravel() for a in errs])
    return s_inf, float(np.sqrt(np.mean(eps**2))), float(np.abs(eps).max())


def widths(sigma: float, kalman: bool, runs: int) -> list[tuple[float, int, float]]:
    s_inf = steady_sigma(sigma, kalman)
    out = []
    for kappa in KAPPAS:
        over = {
            **DISTURBED,
            **sensor(sigma, kalman),
            "funnel.mu_inf": kappa * s_inf,
            "funnel.mu0": max(4.0, kappa * s_inf),
            "navigation.check": False,
        }
        scs = [
            ppcrl.load_scenario("paper", {**over, "sim.seed": k}, unset=UNSET) for k in range(runs)
        ]
        ms = [r.metrics for r in ppcrl.simulate_runs(scs)]
        left = sum(m["funnel_violations"] > 0 for m in ms)
        worst = max(m["max_funnel_ratio"] for m in ms)
        out.append((kappa, left, worst))
    return out


def main() -> None:
    runs = int(sys.argv[1]) if len(sys.argv) > 1 else 200
    print("## 1. the filter's σ against the true estimate error (steady window, 8 runs)\n")
    print("| fixes | σ (m) | filter σ∞ (m) | true RMS ε (m) | largest |ε| (m) | largest/σ∞ |")
    print("|---|--:|--:|--:|--:|--:|")
    for kalman in (True, False):
        for sigma in SIGMAS if kalman else SIGMAS[:2]:
            s, rms, big = honesty(sigma, kalman)
            label = "10 Hz, Kalman" if kalman else "100 Hz, raw"
            print(f"| {label} | {sigma:g} | {s:.3g} | {rms:.3g} | {big:.3g} | {big / s:.2f} |")
    print(f"\n## 2. runs (of {runs}) that left the funnel, μ∞ = κ σ∞\n")
    print("| fixes | σ (m) | σ∞ (m) | " + " | ".join(f"κ = {k:g}" for k in KAPPAS) + " |")
    print("|---|--:|--:|" + "--:|" * len(KAPPAS))
    for kalman in (True, False):
        for sigma in SIGMAS if kalman else SIGMAS[:2]:
            s = steady_sigma(sigma, kalman)
            cells = [f"{left} ({worst:.2f})" for _, left, worst in widths(sigma, kalman, runs)]
            label = "10 Hz, Kalman" if kalman else "100 Hz, raw"
            print(f"| {label} | {sigma:g} | {s:.3g} | " + " | ".join(cells) + " |")
    print("\ncells: runs that left the funnel (worst |ω|/ζ over the setting's runs)")


if __name__ == "__main__":
    main()
