"""The per-UAV navigation filter: a Kalman filter on position, velocity disturbance and the
sensor's drift, fed by position fixes and predicted by the UAV's own air velocity.

Per axis (x, y, z; the three axes share one model and one covariance) the state is
(p, w, d): the position p (m), the velocity disturbance w (m/s) — wind plus l(t), what
moves the UAV beside its air velocity u = v (cθ cψ, cθ sψ, sθ), eq. (1) — and the drift d
(m) of the fixes. Over a step dt:

  p ← p + dt (u_prev + u)/2 + dt w,   w ← w (a random walk, intensity q_w),
  d ← a d, a = e^(−dt/τ_d) (the sensor's Gauss–Markov drift, stationary σ_d),

and a fix z, taken τ seconds ago (the sensor's delay), measures p − τ (u + w) + d plus white
noise of σ. A constant bias is not in the model: from fixes alone it cannot be told from the
position (`ppcrl.engine.navigation` counts it against the funnel instead). The filter's
model is the sensor's declared accuracy (σ, σ_d, τ_d) and `navigation.wind_walk`; the
covariance depends on neither the fixes nor the state, so every UAV of a run has the same
gains (the check before a run computes the same recursion, `covariance_step`).

Rows of NAV: `ppcrl.core.layout` (NAV_POS …, NAV_COV: pp, pw, pd, ww, wd, dd).
"""

from ppcrl.core import layout as L
from ppcrl.core.jit import jit, jit_internal
from ppcrl.core.libm import exp

#: the filter's process noise on the position itself ((m)²/s): what the trapezoid on the
#: air velocity misses of the plant's RK4 step, and a floor that keeps the covariance
#: positive definite
Q_POSITION = 1e-6


@jit_internal
def drift_step(dt, sd, tau_d):
    """The drift state's decay a = e^(−dt/τ_d) over a step and the variance σ_d² (1 − a²)
    it gains, as the sensor's drift model (`ppcrl.core.step.measure`); (1, 0) without
    drift."""
    if sd > 0.0:
        a = exp(-dt / tau_d)
        return a, sd * sd * (1.0 - a * a)
    return 1.0, 0.0


@jit_internal
def covariance_step(c, dt, qw, a, qd, fix, r, tau):
    """The covariance (pp, pw, pd, ww, wd, dd) after one step's prediction (F c Fᵀ + Q)
    and, when `fix`, the update by a fix of variance r (m²) taken tau s ago; returns the
    new covariance and the gains (k_p, k_w, k_d) (zeros without a fix)."""
    pp, pw, pd, ww, wd, dd = c
    pp = pp + 2.0 * dt * pw + dt * dt * ww + Q_POSITION * dt
    pw = pw + dt * ww
    pd = a * (pd + dt * wd)
    ww = ww + qw * dt
    wd = a * wd
    dd = a * a * dd + qd
    if not fix:
        return (pp, pw, pd, ww, wd, dd), (0.0, 0.0, 0.0)
    # H = (1, −τ, 1): P Hᵀ, the innovation's variance S, the gains P Hᵀ / S
    g0 = pp - tau * pw + pd
    g1 = pw - tau * ww + wd
    g2 = pd - tau * wd + dd
    s = g0 - tau * g1 + g2 + r
    k0, k1, k2 = g0 / s, g1 / s, g2 / s
    c = (pp - k0 * g0, pw - k0 * g1, pd - k0 * g2, ww - k1 * g1, wd - k1 * g2, dd - k2 * g2)
    return c, (k0, k1, k2)


@jit_internal
def estimate(NAV, i, k, dt, fix, z, u, r, qw, sd, tau_d, tau, warm, truth, wtrue):
    """Agent i's filter at sample k: predict from k − 1 (k > 0) with the air velocities
    u_prev (NAV_U) and u (3-tuple, m/s), update with the fix z (3-tuple, m) when `fix`;
    returns the position estimate (3-tuple, m). At k = 0 it starts either at the fix
    (`warm` false: the covariance `ppcrl.engine.batch` set is σ² + σ_d², −σ_d²,
    wind_prior²) or converged (`warm`: the true position `truth`, velocity disturbance
    `wtrue` and drift, each plus the error `ppcrl.engine.setup` drew from the steady
    covariance, which the batch set; the draws wait in NAV_POS, NAV_WIND, NAV_BIAS)."""
    if k == 0:
        for ax in range(3):
            if warm:
                NAV[L.NAV_POS + ax, i] = truth[ax] + NAV[L.NAV_POS + ax, i]
                NAV[L.NAV_WIND + ax, i] = wtrue[ax] + NAV[L.NAV_WIND + ax, i]
                NAV[L.NAV_BIAS + ax, i] = NAV[L.NAV_DRIFT + ax, i] + NAV[L.NAV_BIAS + ax, i]
            else:
                NAV[L.NAV_POS + ax, i] = z[ax]
                NAV[L.NAV_WIND + ax, i] = 0.0
                NAV[L.NAV_BIAS + ax, i] = 0.0
            NAV[L.NAV_U + ax, i] = u[ax]
        return (NAV[L.NAV_POS, i], NAV[L.NAV_POS + 1, i], NAV[L.NAV_POS + 2, i])
    a, qd = drift_step(dt, sd, tau_d)
    c0 = L.NAV_COV
    cov = (
        NAV[c0, i],
        NAV[c0 + 1, i],
        NAV[c0 + 2, i],
        NAV[c0 + 3, i],
        NAV[c0 + 4, i],
        NAV[c0 + 5, i],
    )
    cov, gains = covariance_step(cov, dt, qw, a, qd, fix, r, tau)
    for j in range(6):
        NAV[c0 + j, i] = cov[j]
    for ax in range(3):
        w = NAV[L.NAV_WIND + ax, i]
        pos = NAV[L.NAV_POS + ax, i] + dt * (0.5 * (NAV[L.NAV_U + ax, i] + u[ax]) + w)
        d = a * NAV[L.NAV_BIAS + ax, i]
        if fix:
            y = z[ax] - (pos - tau * (u[ax] + w) + d)
            pos += gains[0] * y
            w += gains[1] * y
            d += gains[2] * y
        NAV[L.NAV_POS + ax, i] = pos
        NAV[L.NAV_WIND + ax, i] = w
        NAV[L.NAV_BIAS + ax, i] = d
        NAV[L.NAV_U + ax, i] = u[ax]
    return (NAV[L.NAV_POS, i], NAV[L.NAV_POS + 1, i], NAV[L.NAV_POS + 2, i])


@jit
def position_sigma(c, dt, qw, sd, tau_d, every, r, tau, steps, out):
    """The filter's position σ (m) at samples 1 … steps into out[1 …] (out[0]: at the first
    fix), from the covariance c at the first fix, with a fix every `every` steps — what
    `estimate` computes for every UAV, whatever the fixes say."""
    a, qd = drift_step(dt, sd, tau_d)
    out[0] = c[0] ** 0.5
    for k in range(1, steps + 1):
        c, _ = covariance_step(c, dt, qw, a, qd, every <= 1 or k % every == 0, r, tau)
        out[k] = c[0] ** 0.5


@jit
def steady_covariance(c, dt, qw, sd, tau_d, every, r, tau, out):
    """out (6,) the covariance right after a fix once the recursion has settled (from c,
    at most 10⁶ steps, until a fix changes no entry by more than 1e-14 relative)."""
    a, qd = drift_step(dt, sd, tau_d)
    prev = c
    for k in range(1, 1000001):
        fix = every <= 1 or k % every == 0
        c, _ = covariance_step(c, dt, qw, a, qd, fix, r, tau)
        if fix:
            done = True
            for j in range(6):
                if abs(c[j] - prev[j]) > 1e-14 * (abs(c[j]) + 1e-300):
                    done = False
            prev = c
            if done:
                break
    for j in range(6):
        out[j] = c[j]
