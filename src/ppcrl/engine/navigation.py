"""What navigation allows the funnel: the check before a run (`navigation.check`).

The controller keeps the error it sees, ω̂ = ω + ε (ε the position error of what it is
given), inside ζ(t); the true error ω stays inside only if ζ leaves room for ε. Per axis
the room taken is

  NAV_SIGMAS σ_ε(t) + |bias| + (without the filter) v_r τ + v_r (Δ − dt),

σ_ε the navigation error's standard deviation — the filter's covariance
(`ppcrl.core.navigation.position_sigma`, the same recursion every UAV runs) with
`navigation.estimator = "kalman"`, else √(σ² + σ_d²) of the raw fixes — |bias| the
sensor's constant bias (no filter can tell it from the position), v_r τ what a sensor delay
τ shifts an unfiltered fix by, and v_r (Δ − dt) how far the UAV flies while a fix is held
Δ = 1/gnss_rate. NAV_SIGMAS is measured, not derived: docs/navigation.md gives the runs.
"""

import math
from functools import lru_cache

import numpy as np

from ppcrl.core.navigation import position_sigma, steady_covariance
from ppcrl.errors import ScenarioError
from ppcrl.scenario.schema import Scenario

#: how many σ of the navigation error the funnel must leave room for
#: (`python benchmarks/navigation/sigmas.py`, docs/navigation.md)
NAV_SIGMAS = 8.0
AXES = ("x", "y", "z")


def gnss_every(sc: Scenario) -> int:
    """Steps between position fixes (`sensors.gnss_rate_hz`; 1: every step)."""
    rate = sc.sensors.gnss_rate_hz
    return 1 if rate is None else max(1, round(1.0 / (rate * sc.sim.dt)))


def cold_covariance(sc: Scenario) -> tuple[float, float, float, float, float, float]:
    """The filter's covariance (pp, pw, pd, ww, wd, dd) at a cold first fix: the estimate
    starts at the fix, so its error is the fix's noise and drift (σ² + σ_d², and −σ_d²
    with the drift estimate's), the velocity disturbance's `navigation.wind_prior`²."""
    sen = sc.sensors
    s2, d2 = sen.noise_sigma_m**2, sen.drift_sigma_m**2
    return (s2 + d2, 0.0, -d2, sc.navigation.wind_prior**2, 0.0, d2)


@lru_cache(maxsize=64)
def _steady(c0, dt, qw, sd, tau_d, every, r, tau) -> tuple[float, ...]:
    out = np.empty(6)
    steady_covariance(c0, dt, qw, sd, tau_d, every, r, tau, out)
    return tuple(float(v) for v in out)


def _model(sc: Scenario) -> tuple:
    sen, dt = sc.sensors, sc.sim.dt
    tau = round(sen.delay_s / dt) * dt
    return (
        dt,
        sc.navigation.wind_walk**2,
        sen.drift_sigma_m,
        sen.drift_tau_s,
        gnss_every(sc),
        sen.noise_sigma_m**2,
        tau,
    )


def covariance0(sc: Scenario) -> tuple[float, float, float, float, float, float]:
    """The filter's covariance at k = 0: the steady one after a fix with
    `navigation.start = "converged"`, else `cold_covariance`."""
    cold = cold_covariance(sc)
    if sc.navigation.start != "converged" or sc.navigation.estimator != "kalman":
        return cold
    pp, pw, pd, ww, wd, dd = _steady(cold, *_model(sc))
    return (pp, pw, pd, ww, wd, dd)


def start_errors(sc: Scenario, m: int, rng: np.random.Generator) -> np.ndarray:
    """(m, 3, 3) each UAV's and axis's starting estimate error (position m, velocity
    disturbance m/s, drift m), drawn from the steady covariance; zeros without a
    converged start (and then nothing is drawn, so no other draw moves)."""
    out = np.zeros((m, 3, 3))
    if sc.navigation.estimator != "kalman" or sc.navigation.start != "converged":
        return out
    pp, pw, pd, ww, wd, dd = covariance0(sc)
    cov = np.array([[pp, pw, pd], [pw, ww, wd], [pd, wd, dd]])
    vals, vecs = np.linalg.eigh(cov)
    root = vecs * np.sqrt(np.clip(vals, 0.0, None))  # root @ rootᵀ = cov (semi-definite)
    return rng.standard_normal((m, 3, 3)) @ root.T


@lru_cache(maxsize=64)
def _sigma(c0, dt, qw, sd, tau_d, every, r, tau, steps) -> np.ndarray:
    out = np.empty(steps + 1)
    position_sigma(c0, dt, qw, sd, tau_d, every, r, tau, steps, out)
    out.setflags(write=False)
    return out


def error_sigma(sc: Scenario, steps: int) -> np.ndarray:
    """(steps + 1,) σ of the position the controller is given, per sample (m)."""
    sen = sc.sensors
    if sc.navigation.estimator != "kalman":
        return np.full(steps + 1, math.hypot(sen.noise_sigma_m, sen.drift_sigma_m))
    return _sigma(covariance0(sc), *_model(sc), steps)


def check(sc: Scenario, mu0: np.ndarray, rho: float, speed: float, steps: int) -> None:
    """ScenarioError on funnel.mu_inf (or funnel.mu0) when ζ(t), on some axis and sample,
    is narrower than the room navigation takes (module docstring); mu0 (M, 3) the funnels'
    μ₀, rho their rate (1/s), `speed` the fastest the leader flies (m/s). What the
    controller itself needs beside it (its transient from the initial errors, its steady
    error under disturbances) is not counted: docs/navigation.md measures both."""
    sen, nav, dt = sc.sensors, sc.navigation, sc.sim.dt
    if not nav.check or mu0.size == 0:
        return
    sigma = error_sigma(sc, steps)
    kalman = nav.estimator == "kalman"
    fixed = 0.0 if kalman else speed * (round(sen.delay_s / dt) * dt + (gnss_every(sc) - 1) * dt)
    if sigma.max() == 0.0 and fixed == 0.0 and not any(sen.bias_m):
        return
    room = NAV_SIGMAS * sigma[:, None] + np.abs(np.array(sen.bias_m))[None, :] + fixed
    t = np.arange(steps + 1) * dt

    def what(k: int) -> str:
        if sigma[k] == 0.0:
            return "the fixes are exact"
        if kalman:
            return f"the filter's σ is {sigma[k]:.3g} m (fixes σ {sen.noise_sigma_m:g} m)"
        return f"the fixes' σ is {sigma[k]:.3g} m unfiltered"

    terms = [f"{NAV_SIGMAS:g} σ"] + (["|bias|"] if any(sen.bias_m) else [])
    if fixed:
        terms.append(f"{fixed:.3g} m of delay and held fixes at {speed:g} m/s")
    small = mu0.min(axis=0)
    mu_inf = sc.funnel.mu_inf
    decay = np.exp(-rho * t)[:, None]
    zeta = (small[None, :] - mu_inf) * decay + mu_inf  # ζ(t) = (μ₀ − μ∞) e^(−ρt) + μ∞
    short = room - zeta
    k, ax = (int(v) for v in np.unravel_index(int(np.argmax(short)), short.shape))
    if short[k, ax] <= 0.0:
        return
    # the least μ∞ that fits every later sample (room ≤ μ₀ e^(−ρt) + μ∞ (1 − e^(−ρt))),
    # or, when the start itself is too narrow or none up to μ₀ fits, the least μ₀
    least_inf = math.inf
    if rho > 0 and room[0, ax] <= small[ax]:
        d = decay[1:, 0]
        least_inf = float(((room[1:, ax] - small[ax] * d) / (1.0 - d)).max())
    if least_inf <= small[ax]:
        field, fix = "funnel.mu_inf", f"widen it to μ∞ ≥ {_round_up(least_inf):g} m"
    else:
        # μ∞ at least the room of the run's last tenth (where the filter has settled),
        # then the least μ₀ over the samples that still want more
        late = _round_up(float(room[(9 * steps) // 10 :, ax].max()))
        wide = max(mu_inf, late)
        over = room[:, ax] > wide
        least0 = float((wide + (room[over, ax] - wide) / decay[over, 0]).max(initial=wide))
        field, fix = "funnel.mu0", f"widen μ₀ to ≥ {_round_up(least0):g} m"
        if wide > mu_inf:
            field = "funnel.mu_inf"
            fix = f"widen it to μ∞ ≥ {wide:g} m and μ₀ ≥ {_round_up(least0):g} m"
    raise ScenarioError(
        field,
        f"the funnel on {AXES[ax]} is narrower than navigation allows: {what(k)}; it must "
        f"leave {' + '.join(terms)} = {room[k, ax]:.3g} m at t = {t[k]:.2f} s, where ζ = "
        f"{zeta[k, ax]:.3g} m: {fix}, or set navigation.check = false to run it anyway "
        "(docs/navigation.md)",
    )


def _round_up(x: float) -> float:
    """x rounded up to 2 significant digits (a bound to quote and set)."""
    if x <= 0:
        return 0.0
    q = 10.0 ** (math.floor(math.log10(x)) - 1)
    return math.ceil(x / q - 1e-9) * q
