"""What the aircraft allows: the plant's limits, the limits-aware law's bounds, and whether
a funnel can be met from its initial errors (docs/limits.md).

The plant's limits (`plant.*`) bound the first-order model's rates: |v̇| ≤ a_max,
|ψ̇| ≤ g tan φ_max / v, |θ̇| ≤ θ̇_max. With `controller.limits = "aware"` the law knows them
and the actuators' command rate limits (`actuators.*`):

- a command steps from the state by at most what the nominal autopilot (rates η) turns
  into the command rate limits, |v* − v| ≤ v̇*_max/η_v, |ψ* − ψ| ≤ ψ̇*_max/η_ψ,
  |θ* − θ| ≤ θ̇*_max/η_θ, so that a rate limiter never runs far ahead of the aircraft;
- each axis of the velocity correction (along, cross, vertical in the leader's heading
  frame) stays below the speed from which the error can still be braked to zero,
  √(2 a |ω| + (a τ)²) − a τ (the square-root controller), with a = `brake_fraction` of
  the tightest acceleration (along: a_max or v̇*_max; cross: g tan φ_max or v_r ψ̇*_max;
  vertical: v_r θ̇_max) and τ the loop's lag (1/k_v, 1/η_ψ, 1/η_θ, plus 1/η where a
  command rate limiter must first bring the command back past the state), plus the
  disturbance's constant part on that axis (the correction must cancel it at zero error;
  `steady_disturbance`).

Without limits, or with "ignore", every bound is inf and the law is the unlimited one bit
for bit.
"""

import math

import numpy as np

from ppcrl.core import layout as L
from ppcrl.core.controller import brake_constants
from ppcrl.core.jit import jit
from ppcrl.engine.path import G0
from ppcrl.scenario.schema import Scenario


def steady_disturbance(sc: Scenario) -> np.ndarray:
    """(along, cross, vertical) bound of the disturbance's constant part (m/s): the constant
    wind plus a constant `disturbance`, horizontal axes combined (the heading turns them
    into either). The law must cancel it at zero error, so the braking bound adds it; the
    varying parts (gusts, turbulence, sinusoids) it does not add: a correction that may
    exceed the braking speed overshoots, and under command rate limits oscillates
    (docs/limits.md)."""
    total = _steady_world(sc)
    horizontal = math.hypot(total[0], total[1])
    return np.array([horizontal, horizontal, total[2]])


def _lateral(sc: Scenario) -> float:
    """g tan φ_max (m/s²): the bank limit's lateral acceleration (inf: none)."""
    bank = sc.plant.bank_max_deg
    return G0 * math.tan(math.radians(bank)) if math.isfinite(bank) else math.inf


def law_bounds(sc: Scenario) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The limits-aware law's constants, each (3,) for speed, course, pitch (or along,
    cross, vertical): the governor's bounds on the command's step from the state (m/s,
    rad, rad), the braking decelerations (m/s²; cross and vertical at the leader's initial
    speed v_r: a turn's lateral acceleration v_r ψ̇, a climb's v_r θ̇) and the braking lags
    (s); all inf (lags 0) with `controller.limits = "ignore"` (module docstring)."""
    pl, act, ctl = sc.plant, sc.actuators, sc.controller
    if ctl.limits != "aware":
        return np.full(3, math.inf), np.full(3, math.inf), np.zeros(3)
    eta = np.array(sc.autopilot.eta, dtype=float)
    rates = np.array(
        [act.speed_rate, math.radians(act.course_rate_deg_s), math.radians(act.pitch_rate_deg_s)]
    )
    k = ctl.brake_fraction
    v_r = sc.leader.speed
    qmax = math.radians(pl.pitch_rate_max_deg_s)
    decel = k * np.array(
        [
            min(pl.accel_max, rates[0]),
            min(_lateral(sc), v_r * rates[1]),
            v_r * min(qmax, rates[2]),
        ]
    )
    lag = np.array([1.0 / ctl.k_v, 1.0 / eta[1], 1.0 / eta[2]])
    lag = lag + np.where(np.isfinite(rates), 1.0 / eta, 0.0)
    return k * rates / eta, decel, lag


def fill(P: np.ndarray, sc: Scenario) -> None:
    """The plant's limits and the limits-aware law's bounds: rows PLANT_ACC … BRK_D of
    the run's (NRP,) parameters (module docstring)."""
    pl = sc.plant
    P[L.PLANT_ACC] = pl.accel_max
    P[L.PLANT_LAT] = _lateral(sc)
    P[L.PLANT_Q] = math.radians(pl.pitch_rate_max_deg_s)
    gov, decel, lag = law_bounds(sc)
    P[L.GOV_V], P[L.GOV_PSI], P[L.GOV_TH] = gov
    for c in range(3):
        P[L.BRK_K1 + c], P[L.BRK_K3 + c] = brake_constants(float(decel[c]), float(lag[c]))
    aware = sc.controller.limits == "aware"
    P[L.BRK_D : L.BRK_D + 3] = steady_disturbance(sc) if aware else 0.0


# ---- feasibility of the funnel from the initial errors -----------------------------------

#: time step (s) of the closing-distance grid the check evaluates
CHECK_DT = 0.01
#: the longest stretch (s) from the start that the check follows
HORIZON = 20.0
#: the range of ρ (1/s) the check's bisection searches, and its steps (on log ρ)
RHO_LO = 1e-4
RHO_HI = 64.0
BISECTIONS = 14
#: the share of the largest feasible ρ that `funnel.rho = "auto"` takes
AUTO_SHARE = 0.5
AXES = ("x", "y", "z")


def authority(
    sc: Scenario, course: float, seen0: np.ndarray, mu_inf: float, mu0: np.ndarray
) -> tuple[np.ndarray, ...]:
    """(U, A, τ, D, push, brake): per follower and world axis (M, 3) the closing speed (m/s) the
    law can command towards zero error, the acceleration (m/s²) it can reach, the time
    constant (s) of its response, and the speed (m/s) pushing the error outwards
    throughout, at t = 0 from the leader's course `course` (rad) and the initial errors
    seen0 (M, 3) in funnels ζ(0) = mu0 (M, 3); push (2, M, 3) a decaying outward speed and
    its time constant (s).

    D is the disturbance's constant part on each world axis (`_steady_world`): gusts,
    turbulence and sinusoids are left out (a bound on them treated as a steady push rejects
    what flies). The
    push is what the vertical and cross-track corrections cost on the along-track axis: the
    speed must rise by Δv = v_r (1/(cos θ_c cos ψ_c) − 1) (θ_c, ψ_c the flight-path and
    course offsets of the largest corrections, where those errors exceed μ∞) and until it
    has the follower falls behind by Δv (τ_v − τ_tilt) + Δv²/(2a); when the corrections end it must
    shed Δv again and runs ahead by as much. brake (2, M, 3): the law's braking bound's
    deceleration and lag on each axis (inf: none).
    Horizontal axes that the course does not align with the leader's heading frame
    (within 1°) take the smaller authority and the larger lag of along and cross. Rates
    are the slowest the autopilot uncertainty allows (η − Δη range)."""
    env, pl, act, ctl = sc.envelope, sc.plant, sc.actuators, sc.controller
    v_r = sc.leader.speed
    eta = np.array(sc.autopilot.eta, dtype=float)
    lo = np.array(sc.autopilot.delta_eta_range, dtype=float)
    slow = np.clip((eta - lo) / eta, 1e-3, 1.0)  # the slowest true rate, as a share
    forward = min((env.along_max - 1.0) * v_r, env.speed_max - v_r)
    backward = min((1.0 - env.along_min) * v_r, v_r - env.speed_min)
    cross = env.cross * v_r
    # vertical: the correction, or the climb the pitch limit allows at the speed the full
    # vertical correction asks for
    v_climb = math.hypot(v_r, env.vertical * v_r)
    vert = min(env.vertical * v_r, v_climb * math.sin(math.radians(env.pitch_max_deg)))
    lat = _lateral(sc)
    # a command rate limiter lets the aware law step the command by brake_fraction of what
    # the nominal autopilot turns into that rate (`fill`: GOV_*), so it gets that share
    gov = ctl.brake_fraction if ctl.limits == "aware" else 1.0
    a_along = min(pl.accel_max, gov * act.speed_rate) * slow[0]
    a_cross = min(lat, gov * v_r * math.radians(act.course_rate_deg_s)) * slow[1]
    q = min(math.radians(pl.pitch_rate_max_deg_s), gov * math.radians(act.pitch_rate_deg_s))
    a_vert = v_r * q * slow[2]
    limited = np.isfinite([act.speed_rate, act.course_rate_deg_s, act.pitch_rate_deg_s])
    lag = np.array([1.0 / ctl.k_v, 1.0 / eta[1], 1.0 / eta[2]])
    lag = (lag + np.where(limited, 1.0 / eta, 0.0)) / slow
    m = seen0.shape[0]
    c, s = math.cos(course), math.sin(course)
    along0 = seen0[:, 0] * c + seen0[:, 1] * s
    cross0 = -seen0[:, 0] * s + seen0[:, 1] * c
    # the along-track speed towards zero error: a follower ahead (along > 0) slows down
    u_along = np.where(along0 > 0, backward, forward)
    aligned_x = abs(c) > math.cos(math.radians(1.0))
    aligned_y = abs(s) > math.cos(math.radians(1.0))
    # the corrections' cost in horizontal speed: the vertical and cross corrections u_v,
    # u_c (each the smallest of its cap, the law's correction at the start, `_law`, and its
    # braking bound) tilt the velocity by θ_c = asin(u_v/v_r), ψ_c = atan(u_c/v_r), so the
    # speed must rise by Δv = v_r (1/(cos θ_c cos ψ_c) − 1) to keep the along-track
    # speed; until the speed loop has, the follower falls behind by Δv τ_v + Δv²/(2a)
    _, (b_along, b_cross, b_vert), lag_b = law_bounds(sc)
    u_c = np.minimum(cross, _law(np.abs(cross0), mu0[:, 1], ctl.c))
    u_c = np.minimum(u_c, _brake(np.abs(cross0), b_cross, lag_b[1]))
    u_v = np.minimum(vert, _law(np.abs(seen0[:, 2]), mu0[:, 2], ctl.c))
    u_v = np.minimum(u_v, _brake(np.abs(seen0[:, 2]), b_vert, lag_b[2]))
    cos_c = np.cos(np.arctan2(u_c, v_r)) * np.cos(np.arcsin(np.minimum(u_v / v_r, 1.0)))
    dv = v_r * (1.0 / cos_c - 1.0)
    # the speed loop lags the tilt by the difference of their time constants
    behind = max(lag[0] - min(lag[1], lag[2]), 0.0)
    fall = dv * behind + (dv * dv / (2.0 * a_along) if math.isfinite(a_along) else 0.0)
    coupling = dv  # behind: it slows the follower; ahead: the speed it gained overshoots
    coupling_time = np.where(dv > 0, fall / np.maximum(dv, 1e-12), 0.0)
    U = np.empty((m, 3))
    A = np.empty((m, 3))
    tau = np.empty((m, 3))
    D = np.tile(_steady_world(sc), (m, 1))
    push = np.zeros((2, m, 3))  # the coupling push: its speed and decay time
    for k in range(2):
        along_axis = aligned_x if k == 0 else aligned_y
        cross_axis = aligned_y if k == 0 else aligned_x
        if along_axis:
            U[:, k], A[:, k], tau[:, k] = u_along, a_along, lag[0]
        elif cross_axis:
            U[:, k], A[:, k], tau[:, k] = cross, a_cross, lag[1]
        else:
            U[:, k] = np.minimum(u_along, cross)
            A[:, k] = min(a_along, a_cross)
            tau[:, k] = max(lag[0], lag[1])
        if not cross_axis:
            push[0, :, k], push[1, :, k] = coupling, coupling_time
    U[:, 2], A[:, 2], tau[:, 2] = vert, a_vert, lag[2]
    # the law's own braking bound per axis (`fill`, rows BRK_*): deceleration and lag
    brake = np.full((2, m, 3), math.inf)
    if ctl.limits == "aware":
        for k in range(2):
            if aligned_x if k == 0 else aligned_y:
                brake[0, :, k], brake[1, :, k] = b_along, lag_b[0]
            elif aligned_y if k == 0 else aligned_x:
                brake[0, :, k], brake[1, :, k] = b_cross, lag_b[1]
            else:
                brake[0, :, k], brake[1, :, k] = min(b_along, b_cross), max(lag_b[:2])
        brake[0, :, 2], brake[1, :, 2] = b_vert, lag_b[2]
    return U, A, tau, D, push, brake


def _steady_world(sc: Scenario) -> np.ndarray:
    """(x, y, z) bound of the disturbance's constant part (m/s), per world axis: the
    constant wind plus a constant `disturbance`."""
    total = np.abs(np.array(sc.wind.constant, dtype=float))
    if sc.disturbance.kind == "constant":
        total = total + np.abs(np.array(sc.disturbance.amplitude, dtype=float))
    return total


def _law(w: np.ndarray, zeta: np.ndarray, c: float) -> np.ndarray:
    """The PPC law's feedback speed (m/s) for an error |w| (m) in a funnel ζ (m): ν c e with
    e = 2 artanh(q), ν = 2/(ζ (1 − q²)), q = w/ζ (`ppcrl.core.funnel.transform`)."""
    q = np.clip(w / zeta, 0.0, 1.0 - 1e-9)
    return 2.0 / (zeta * (1.0 - q * q)) * c * 2.0 * np.arctanh(q)


def _brake(w: np.ndarray, decel: float, lag: float) -> np.ndarray:
    """The law's braking bound (m/s) for an error |w| (m): √(2 a w + (a τ)²) − a τ
    (`ppcrl.core.controller.brake_speed`); inf without one (a inf or 0)."""
    if not 0.0 < decel < math.inf:
        return np.full_like(w, math.inf)
    at = decel * lag
    return np.sqrt(2.0 * decel * w + at * at) - at


@jit
def _fails(rho, w0, span, mu_inf, c, U, A, tau, D, pv, pt, ab, tb, dt, steps, quiet):
    """Whether one axis's worst case leaves its funnel at rate rho within `steps` steps of
    dt (explicit Euler; module `check`).

    The law commands the closing speed min(U, its braking bound √(2 a w + (a τ_b)²) − a τ_b
    where it has one, ν c e + w |ζ̇|/ζ) (the PPC feedback and the funnel's feed-forward,
    `ppcrl.core.controller`); the aircraft follows it with time constant τ (stepped
    exactly, so any τ is stable) and at most A;
    D and the decaying push pv e^(−t/pt) drive the error outwards. After `quiet` s, once
    the ratio w/ζ falls, the feed-forward holds it: the run is over."""
    w = w0
    cl = 0.0
    at = ab * tb
    q_prev = 2.0
    gain = 1.0 - math.exp(-dt / tau)  # the first-order step, exact for any τ
    for n in range(steps):
        t = n * dt
        d = span * math.exp(-rho * t)
        zeta = d + mu_inf
        if w >= zeta:
            return True
        q = max(w, 0.0) / zeta
        if t > quiet and q < q_prev:
            return False
        q_prev = q
        law = 2.0 / (zeta * (1.0 - q * q)) * c * 2.0 * math.atanh(q) + w * rho * d / zeta
        cmd = min(U, law)
        if ab > 0.0:
            cmd = min(cmd, math.sqrt(2.0 * ab * max(w, 0.0) + at * at) - at)
        cl += min(max((cmd - cl) * gain, -A * dt), A * dt)
        w += (D + pv * math.exp(-t / pt) - cl) * dt
    return False


@jit
def _largest(target, w0, span, mu_inf, c, U, A, tau, D, pv, pt, ab, tb, dt, steps, out):
    """out[i]: the largest ρ at which error i does not fail (`_fails`), by bisection on
    log ρ over [RHO_LO, RHO_HI] (inf: RHO_HI passes; 0: RHO_LO fails); with target > 0,
    inf as soon as ρ = target passes (the question is then only whether it does)."""
    for i in range(w0.size):
        quiet = max(5.0 * pt[i], 10.0 * tau[i], 1.0)
        args = (w0[i], span[i], mu_inf, c, U[i], A[i], tau[i], D[i], pv[i], pt[i], ab[i], tb[i])
        if target > 0.0 and not _fails(target, *args, dt, steps, quiet):
            out[i] = math.inf
            continue
        if not _fails(RHO_HI, *args, dt, steps, quiet):
            out[i] = math.inf
            continue
        if _fails(RHO_LO, *args, dt, steps, quiet):
            out[i] = 0.0
            continue
        lo = math.log(RHO_LO)
        hi = math.log(RHO_HI)
        for _ in range(BISECTIONS):
            mid = 0.5 * (lo + hi)
            if _fails(math.exp(mid), *args, dt, steps, quiet):
                hi = mid
            else:
                lo = mid
        out[i] = math.exp(lo)


def largest_rho(
    w0: np.ndarray,
    mu0: np.ndarray,
    mu_inf: float,
    c: float,
    U: np.ndarray,
    A: np.ndarray,
    tau: np.ndarray,
    D: np.ndarray,
    push: np.ndarray,
    brake: np.ndarray,
    horizon: float,
    target: float = 0.0,
) -> np.ndarray:
    """(M, 3) the largest ρ (1/s) for which the worst case of each axis (`_fails`) stays
    inside its funnel over the horizon (s) (inf: any ρ up to RHO_HI, or with target > 0 at
    least target; 0: not even RHO_LO)."""
    finite = np.isfinite(brake[0])
    cols = [
        np.ascontiguousarray(np.broadcast_to(x, w0.shape), dtype=float).ravel()
        for x in (
            np.abs(w0),
            mu0 - mu_inf,
            U,
            A,
            np.maximum(tau, 1e-9),
            D,
            push[0],
            np.maximum(push[1], 1e-9),
            np.where(finite, brake[0], 0.0),
            np.where(finite, brake[1], 0.0),
        )
    ]
    w, span, Uf, Af, tf, Df, pv, pt, ab, tb = cols
    out = np.empty_like(w)
    steps = max(1, math.ceil(horizon / CHECK_DT))
    _largest(target, w, span, mu_inf, c, Uf, Af, tf, Df, pv, pt, ab, tb, CHECK_DT, steps, out)
    return out.reshape(w0.shape)


def check(sc: Scenario, seen0: np.ndarray, mu0: np.ndarray, course: float) -> float:
    """The funnel's ρ for the run: `funnel.rho`, checked against the largest feasible one
    (`largest_rho` with `authority`), or with `funnel.rho = "auto"` AUTO_SHARE of the
    smallest largest-feasible ρ over followers and axes (3 significant digits, rounded
    down). Raises ScenarioError on `funnel.rho` naming the follower and axis with the
    smallest feasible ρ, its bound and that ρ. seen0 (M, 3): the errors the funnel
    takes at t = 0 (m); mu0 (M, 3): ζ(0) (m); course: the leader's (rad)."""
    from ppcrl.errors import InfeasibleFunnel

    fun = sc.funnel
    U, A, tau, D, push, brake = authority(sc, course, seen0, fun.mu_inf, mu0)
    horizon = min(sc.sim.duration, HORIZON)
    target = 0.0 if fun.rho == "auto" else float(fun.rho)
    rho_max = largest_rho(
        seen0, mu0, fun.mu_inf, sc.controller.c, U, A, tau, D, push, brake, horizon, target
    )
    auto = fun.rho == "auto"
    if not auto and not fun.check_feasibility:
        return float(fun.rho)
    rho = math.inf if auto else float(fun.rho)
    best = float(np.min(rho_max)) if rho_max.size else math.inf
    if auto and best > 0:
        # nothing binds (every error within μ∞): the paper's rate
        return 0.5 if not math.isfinite(best) else _round_down(AUTO_SHARE * best)
    bad = np.argwhere(rho_max < rho) if not auto else np.argwhere(rho_max <= 0)
    if bad.size:
        order = np.argsort(rho_max[tuple(bad.T)], kind="stable")
        i, k = (int(v) for v in bad[order[0]])
        frac = abs(seen0[i, k]) / mu0[i, k]
        a = A[i, k]
        accel = f"≤ {a:.3g} m/s²" if math.isfinite(a) else "any acceleration"
        best_ik = float(rho_max[i, k])
        pushed = D[i, k] + push[0, i, k]
        out = f", against up to {pushed:.2f} m/s pushing it out" if pushed > 0 else ""
        fix = (
            f'so ρ ≤ {_round_down(best_ik)} 1/s (it is {rho:g}); set funnel.rho = "auto" '
            "or lower it"
            if best_ik > 0
            else "so no ρ meets it, not even 0; start closer to the slot or widen μ₀"
        )
        pairs = f"({len(bad)} axis/UAV pairs in all)"
        env = sc.envelope
        if U[i, k] <= 0:
            raise InfeasibleFunnel(
                "funnel.rho",
                f"UAV {i + 1} cannot follow its funnel on {AXES[k]}: the envelope leaves it "
                f"no along-track speed towards its slot (leader.speed {sc.leader.speed:g} m/s "
                f"against envelope speeds [{env.speed_min:g}, {env.speed_max:g}] m/s) {pairs}",
            )
        raise InfeasibleFunnel(
            "funnel.rho",
            f"UAV {i + 1} cannot follow its funnel on {AXES[k]}: from |ω(0)| = "
            f"{abs(seen0[i, k]):.2f} m ({100 * frac:.0f}% of ζ(0) = {mu0[i, k]:.2f} m) it "
            f"closes at ≤ {U[i, k]:.2f} m/s, {accel}, time constant {tau[i, k]:.2f} s"
            f"{out}, {fix} {pairs}",
        )
    return rho


def _round_down(x: float) -> float:
    """x rounded down to 3 significant digits (0 for x ≤ 0)."""
    if x <= 0:
        return 0.0
    e = math.floor(math.log10(x)) - 2
    return round(math.floor(x / 10.0**e * (1 + 1e-12)) * 10.0**e, -e)
