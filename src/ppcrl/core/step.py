"""One agent's closed-loop step, written once, on its record (`ppcrl.core.record`).

A step of follower i at sample k (t = k dt) is, in order:

1. `measure` (only when the batch has faults): the leader packet (link delay and loss,
   optional extrapolation; with neighbour information the packet `ppcrl.core.tile` formed
   from the neighbours' states), the measured position (bias, drift, noise, delay) and the
   disturbance d(t) = wind + l(t) at t, t + dt/2 and t + dt. Without faults the driver
   fills the same rows with the leader's true state and the wind.
2. `control`: funnel (7), transformed error (8), RBF basis, the law — the position-error
   law of kinds ppc-rl / no-rl / no-ppc or the literal law (22) — actuator limits, U, the
   cost V and the metrics of sample k on the true error.
3. the driver logs sample k (`log_sample`) if it is due; at k = n the step ends here.
4. `learn`: energy and cost integrals, adaptive law (28), learning laws (21), (23) for the
   φ held over the step; `plant_step`: the first-order plant (1)–(2) by RK4 with the
   command held, and the finiteness probe of the new state.

Every function reads and writes the record at `buf[p + ROW*s]` (s the row stride: the
tile's lane count, or 1), calls the core's scalar functions in a fixed order and is
inlined into its driver's loop, so every driver computes the same bits. `NN` (RBF
nodes), `MEASURED`, `LAW` and `TRUE_ERROR` are compile-time choices: each compiled variant of the
driver (`ppcrl.core.variants`) compiles its own copy of these functions with its values,
so the loops over nodes unroll
and the code of a switch that is off is never compiled.
"""

import math

from ppcrl.core import layout as L
from ppcrl.core.actor_critic import _learn_delta, adaptive_step, learn_factors
from ppcrl.core.controller import (
    barrier,
    brake_speed,
    correction,
    desired_velocity,
    governed,
    leader_velocity,
    limits_scalar,
    velocity_error_sq,
    velocity_steps,
)
from ppcrl.core.disturbance import additive
from ppcrl.core.frame import wrap
from ppcrl.core.funnel import transform
from ppcrl.core.jit import jit_internal
from ppcrl.core.libm import exp, f64_to_bits, sincos
from ppcrl.core.navigation import estimate
from ppcrl.core.plant import follower_rk4
from ppcrl.core.rbf import node3
from ppcrl.core.record import (
    A2,
    ACC,
    AG,
    AMAX,
    AMIN,
    BD,
    BK1,
    BK3,
    CH,
    CPMAX,
    CRS,
    CVMAX,
    CVMIN,
    D0,
    DECAY,
    DRIVE,
    ETA,
    ETA_NOM,
    EXT,
    FIN,
    FRAME,
    GB,
    GC,
    GPSI,
    GTH,
    GV,
    IA2,
    KA,
    KC,
    KEY,
    KVE,
    LEAD,
    LPRATE,
    LRATE,
    LVX,
    LVY,
    LVZ,
    MEAS,
    MU0,
    MU_INF,
    N_ACTOR,
    N_CENTRE,
    N_CRITIC,
    N_GAIN,
    N_PHI,
    NB,
    ND,
    NODES,
    NZ,
    OFF,
    PACC,
    PC,
    PH,
    PLAT,
    PMAX,
    PPC,
    PQ,
    PSI,
    RHO,
    RPSI,
    RTH,
    RV,
    SB1,
    SB2,
    SH,
    SLOT,
    SN1,
    SN2,
    SS,
    SV,
    TC,
    TH,
    TRUE_LEAD,
    UU,
    VC,
    VCOST,
    VMAX,
    VMIN,
    VRT,
    ZE,
    E,
    O,
    V,
    W,
    X,
    Y,
    Z,
)
from ppcrl.core.rng import normal, uniform
from ppcrl.core.sample import error_terms

#: compile-time constants of a variant (defaults; `ppcrl.core.variants` sets them per copy)
NN = 7
MEASURED = X


def configure(
    nodes: int, faults: bool, literal: bool, safety: bool = False, external: bool = False
) -> dict:
    """The module constants of a variant: NN, MEASURED (the controller's position rows) and
    the names of the functions `control` calls as LAW and TRUE_ERROR and the position law
    as VELOCITY, so that `control` has no branch on a switch and a switched-off law, fault
    path or filter is never compiled into a variant. `external`: the command comes from a
    controller written in Python (`_external_law`)."""
    law = "_external_law" if external else ("_literal_law" if literal else "_position_law")
    return {
        "NN": nodes,
        "MEASURED": MEAS if faults else X,
        "LAW": law,
        "TRUE_ERROR": "_true_error" if faults else "_same_error",
        "VELOCITY": "_guarded_velocity" if safety else "_plain_velocity",
    }


#: the functions a variant copies, callees before callers
FUNCTIONS = (
    "draws",
    "measure",
    "packet_velocity",
    "_literal_law",
    "_external_law",
    "_desired",
    "_steps",
    "_plain_velocity",
    "_guarded_velocity",
    "_position_law",
    "_same_error",
    "_true_error",
    "_accumulate",
    "control",
    "learn",
    "plant_step",
    "log_sample",
)


@jit_internal
def measure(buf, p, s, i, r, k, t, dt, P, IP, PKT, NAV, MH, LH, RW):
    """Step 1 with faults: leader packet, measured position and disturbance of agent i
    (column of the batch arrays) of run r into its record.

    PKT (7, N) holds each agent's last received packet and its time, NAV (NNAV, N) the
    sensor's drift, the last fix and the navigation filter (`ppcrl.core.navigation`),
    MH (D, 3, N) the measurement history, LH (D, 6, R) the leader history
    (sample k already written), RW (9, R) the run's wind at t, t + dt/2, t + dt.
    """
    if IP[L.NBR, i] == 0:  # the leader's packet; with neighbours `tile._neighbours` made it
        key = IP[L.KEY, i]
        dl = IP[L.LEAD_DELAY, i]
        ks = k - dl if k >= dl else 0
        received = True
        if P[L.LOSS_P, i] > 0.0 and k > 0:
            received = uniform(key, k, 1) >= P[L.LOSS_P, i]
        if received:
            Dl = LH.shape[0]
            for c in range(6):
                PKT[c, i] = LH[ks % Dl, c, r]
            PKT[6, i] = ks * dt
    l0 = PKT[0, i]
    l1 = PKT[1, i]
    l2 = PKT[2, i]
    l3 = PKT[3, i]
    l4 = PKT[4, i]
    l5 = PKT[5, i]
    if IP[L.EXTRAP, i] == 1:
        age = t - PKT[6, i]
        sth, cth = sincos(l5)
        spsi, cpsi = sincos(l4)
        l0 += age * l3 * cth * cpsi
        l1 += age * l3 * cth * spsi
        l2 += age * l3 * sth
    buf[p + LEAD * s] = l0
    buf[p + (LEAD + 1) * s] = l1
    buf[p + (LEAD + 2) * s] = l2
    buf[p + (LEAD + 3) * s] = l3
    buf[p + (LEAD + 4) * s] = l4
    buf[p + (LEAD + 5) * s] = l5
    # disturbance: the run's wind plus this follower's l(t) (first: the filter's converged
    # start takes it at k = 0)
    for c in range(9):
        buf[p + (D0 + c) * s] = RW[c, r]
    if IP[L.DIST_ON, i] == 1:
        for h in range(3):
            q0, q1, q2 = additive(P, i, t + 0.5 * dt * h)
            buf[p + (D0 + 3 * h) * s] += q0
            buf[p + (D0 + 3 * h + 1) * s] += q1
            buf[p + (D0 + 3 * h + 2) * s] += q2
    # measurement of own position
    mx = buf[p + X * s]
    my = buf[p + Y * s]
    mz = buf[p + Z * s]
    if IP[L.MEAS_ON, i] == 1:
        if P[L.DRIFT_SD, i] > 0.0:
            dec = exp(-dt / P[L.DRIFT_TAU, i])
            sd = P[L.DRIFT_SD, i] * math.sqrt(1.0 - dec * dec)
            for ax in range(3):
                NAV[L.NAV_DRIFT + ax, i] = (
                    NAV[L.NAV_DRIFT + ax, i] * dec + sd * buf[p + (ND + ax) * s]
                )
        sig = P[L.NOISE_SD, i]
        mx = mx + P[L.BIAS, i] + NAV[L.NAV_DRIFT, i]
        my = my + P[L.BIAS + 1, i] + NAV[L.NAV_DRIFT + 1, i]
        mz = mz + P[L.BIAS + 2, i] + NAV[L.NAV_DRIFT + 2, i]
        if sig > 0.0:
            mx += sig * buf[p + NZ * s]
            my += sig * buf[p + (NZ + 1) * s]
            mz += sig * buf[p + (NZ + 2) * s]
        dm = IP[L.MEAS_DELAY, i]
        if dm > 0:
            Dm = MH.shape[0]
            MH[k % Dm, 0, i] = mx
            MH[k % Dm, 1, i] = my
            MH[k % Dm, 2, i] = mz
            km = (k - dm if k >= dm else 0) % Dm
            mx = MH[km, 0, i]
            my = MH[km, 1, i]
            mz = MH[km, 2, i]
        every = IP[L.GNSS_EVERY, i]
        fix = every <= 1 or k % every == 0
        if IP[L.NAV_KF, i] == 1:
            sth, cth = sincos(buf[p + TH * s])
            spsi, cpsi = sincos(buf[p + PSI * s])
            v = buf[p + V * s]
            mx, my, mz = estimate(
                NAV,
                i,
                k,
                dt,
                fix,
                (mx, my, mz),
                (v * cth * cpsi, v * cth * spsi, v * sth),
                sig * sig,
                P[L.NAV_QW, i],
                P[L.DRIFT_SD, i],
                P[L.DRIFT_TAU, i],
                dm * dt,
                IP[L.NAV_WARM, i] == 1,
                (buf[p + X * s], buf[p + Y * s], buf[p + Z * s]),
                (buf[p + D0 * s], buf[p + (D0 + 1) * s], buf[p + (D0 + 2) * s]),
            )
        elif every > 1:  # the last fix, held
            if fix:
                NAV[L.NAV_FIX, i] = mx
                NAV[L.NAV_FIX + 1, i] = my
                NAV[L.NAV_FIX + 2, i] = mz
            mx = NAV[L.NAV_FIX, i]
            my = NAV[L.NAV_FIX + 1, i]
            mz = NAV[L.NAV_FIX + 2, i]
    buf[p + MEAS * s] = mx
    buf[p + (MEAS + 1) * s] = my
    buf[p + (MEAS + 2) * s] = mz


@jit_internal
def draws(buf, p, s, k, drift, noise):
    """Step 1, before `measure` (faults): this step's standard normal draws of the drift
    (rows ND, when `drift`) and of the position noise (rows NZ, when `noise`), from the
    agent's key (`ppcrl.core.rng`; streams 10 + axis and 20 + axis). Vectorized."""
    key = f64_to_bits(buf[p + KEY * s])
    for ax in range(3):
        if drift:
            buf[p + (ND + ax) * s] = normal(key, k, 10 + ax)
        if noise:
            buf[p + (NZ + ax) * s] = normal(key, k, 20 + ax)


@jit_internal
def packet_velocity(buf, p, s):
    """Step 1, its vectorized part (faults): the velocity and course cos/sin of the
    leader packet `measure` wrote (rows LEAD …) into rows LVX … SH."""
    lvx, lvy, lvz = leader_velocity(
        buf[p + (LEAD + 3) * s], buf[p + (LEAD + 4) * s], buf[p + (LEAD + 5) * s]
    )
    sh, ch = sincos(buf[p + (LEAD + 4) * s])
    buf[p + LVX * s] = lvx
    buf[p + LVY * s] = lvy
    buf[p + LVZ * s] = lvz
    buf[p + CH * s] = ch
    buf[p + SH * s] = sh


@jit_internal
def _literal_law(buf, p, s, w0, w1, w2, z0, z1, z2, zd0, zd1, zd2):
    """Law (22) as printed on ξ = [ω; Δφ] with the leader feed-forward (kind literal), the
    basis on the 6-vector e with centres [c_j, c_j] (ζ̇ unused). Fills φ and returns what
    `_position_law` returns (e is ω's transform, so et = e)."""
    c = buf[p + GC * s]
    a2 = buf[p + A2 * s]
    l3 = buf[p + (LEAD + 3) * s]
    l4 = buf[p + (LEAD + 4) * s]
    l5 = buf[p + (LEAD + 5) * s]
    e0, _, _ = transform(w0, z0)
    e1, _, _ = transform(w1, z1)
    e2, _, _ = transform(w2, z2)
    e3, nu30, _ = transform(buf[p + V * s] - l3, z0)
    e4, nu31, _ = transform(wrap(buf[p + PSI * s] - l4), z1)
    e5, nu32, _ = transform(buf[p + TH * s] - l5, z2)
    ss = 0.0
    for j in range(NN):
        q = p + (NODES + NB * j) * s
        c0 = buf[q + (N_CENTRE) * s]
        c1 = buf[q + (N_CENTRE + 1) * s]
        c2 = buf[q + (N_CENTRE + 2) * s]
        d2 = 0.0
        dk = e0 - c0
        d2 += dk * dk
        dk = e1 - c1
        d2 += dk * dk
        dk = e2 - c2
        d2 += dk * dk
        dk = e3 - c0
        d2 += dk * dk
        dk = e4 - c1
        d2 += dk * dk
        dk = e5 - c2
        d2 += dk * dk
        f = exp(d2 * buf[q + N_GAIN * s])
        buf[q + N_PHI * s] = f
        ss += f * f
    ee = 0.0
    ee += e0 * e0
    ee += e1 * e1
    ee += e2 * e2
    ee += e3 * e3
    ee += e4 * e4
    ee += e5 * e5
    gain = buf[p + PH * s] * ss / a2
    o0 = 0.0
    o1 = 0.0
    o2 = 0.0
    for j in range(NN):
        q = p + (NODES + NB * j) * s
        f = buf[q + N_PHI * s]
        o0 += buf[q + N_ACTOR * s] * f
        o1 += buf[q + (N_ACTOR + 1) * s] * f
        o2 += buf[q + (N_ACTOR + 2) * s] * f
    u0 = -buf[p + ETA_NOM * s] * nu30 * (c * e3 + e3 * gain + 0.5 * o0)
    u1 = -buf[p + (ETA_NOM + 1) * s] * nu31 * (c * e4 + e4 * gain + 0.5 * o1)
    u2 = -buf[p + (ETA_NOM + 2) * s] * nu32 * (c * e5 + e5 * gain + 0.5 * o2)
    v_cmd = min(max(l3 + u0, buf[p + VMIN * s]), buf[p + VMAX * s])
    pmax = buf[p + PMAX * s]
    th_cmd = min(max(l5 + u2, -pmax), pmax)
    return v_cmd, l4 + u1, th_cmd, ss, ee * ss / a2, e0, e1, e2, o0, o1, o2, e0, e1, e2


@jit_internal
def _external_law(buf, p, s, w0, w1, w2, z0, z1, z2, zd0, zd1, zd2):
    """The command (v*, ψ*, θ*) a controller written in Python put in rows EXT (kinds of
    `kinds.EXTERNAL`, the NMPC of `ppcrl.optimal.mpc`), with e = the transform of ω (so V
    and the cost are the PPC variants') and no learning (s = 0, φ and Ψ̂'s drive 0). What
    the controller saw (the position at rows MEASURED, the packet) goes to the accumulator
    rows A_SEEN_*, for it to read between kernel calls. Returns what `_position_law`
    returns."""
    a = p + ACC * s
    for c in range(3):
        buf[a + (L.A_SEEN_POS + c) * s] = buf[p + (MEASURED + c) * s]
    for c in range(6):
        buf[a + (L.A_SEEN_LEAD + c) * s] = buf[p + (LEAD + c) * s]
    et0, _, _ = transform(w0, z0)
    et1, _, _ = transform(w1, z1)
    et2, _, _ = transform(w2, z2)
    return (
        buf[p + EXT * s],
        buf[p + (EXT + 1) * s],
        buf[p + (EXT + 2) * s],
        0.0,
        0.0,
        et0,
        et1,
        et2,
        0.0,
        0.0,
        0.0,
        et0,
        et1,
        et2,
    )


@jit_internal
def _desired(buf, p, s, ux, uy, uz, b_along, b_cross, b_vert):
    """V_d = V_slot + U_p (m/s), U_p = (ux, uy, uz) saturated in the leader's frame and
    bounded by the braking speeds b_* (`controller.desired_velocity` on the record's rows)."""
    return desired_velocity(
        ux,
        uy,
        uz,
        buf[p + SV * s],  # the slot's velocity: the leader's, plus its turning
        buf[p + (SV + 1) * s],
        buf[p + (SV + 2) * s],
        buf[p + CH * s],
        buf[p + SH * s],
        buf[p + (LEAD + 3) * s],
        buf[p + AMIN * s],
        buf[p + AMAX * s],
        buf[p + CRS * s],
        buf[p + VRT * s],
        b_along,
        b_cross,
        b_vert,
    )


@jit_internal
def _steps(buf, p, s, vx, vy, vz):
    """The command's steps (dv, dψ, θ_d) towards V_d = (vx, vy, vz) from the state
    (`controller.velocity_steps` on the record's rows)."""
    return velocity_steps(
        vx,
        vy,
        vz,
        buf[p + V * s],
        buf[p + PSI * s],
        buf[p + VMIN * s],
        buf[p + VMAX * s],
        buf[p + PMAX * s],
        buf[p + KVE * s],
    )


@jit_internal
def _plain_velocity(buf, p, s, ux, uy, uz, b_along, b_cross, b_vert):
    """The command's steps (dv, dψ, θ_d) from the correction U_p = (ux, uy, uz)."""
    vx, vy, vz = _desired(buf, p, s, ux, uy, uz, b_along, b_cross, b_vert)
    return _steps(buf, p, s, vx, vy, vz)


@jit_internal
def _guarded_velocity(buf, p, s, ux, uy, uz, b_along, b_cross, b_vert):
    """`_plain_velocity` with the separation filter between V_d and the command: V_d
    projected onto the barriers the tile driver wrote (rows SN1 … SB2,
    `controller.barrier`), each sample it moved V_d counted (accumulator A_SAFE). Only the
    variants of batches with the filter on compile it, as the barrier's selects stop
    LLVM vectorizing the lane loop (docs/safety.md)."""
    vx, vy, vz = _desired(buf, p, s, ux, uy, uz, b_along, b_cross, b_vert)
    vx, vy, vz, guarded = barrier(
        vx,
        vy,
        vz,
        buf[p + SN1 * s],
        buf[p + (SN1 + 1) * s],
        buf[p + (SN1 + 2) * s],
        buf[p + SB1 * s],
        buf[p + SN2 * s],
        buf[p + (SN2 + 1) * s],
        buf[p + (SN2 + 2) * s],
        buf[p + SB2 * s],
    )
    a = p + ACC * s
    n_safe = buf[a + L.A_SAFE * s]
    buf[a + L.A_SAFE * s] = n_safe + 1.0 if guarded else n_safe
    return _steps(buf, p, s, vx, vy, vz)


@jit_internal
def _position_law(buf, p, s, w0, w1, w2, z0, z1, z2, zd0, zd1, zd2):
    """The working design of (22) (kinds ppc-rl, no-rl, no-ppc; `ppcrl.core.controller`):
    U_p = −ν ⊙ (c e + e Ψ̂ ‖φ‖²/(2a²) + ½ χ̂_aᵀφ) + ω ζ̇/ζ, saturated in the leader's frame
    and turned into (v*, ψ*, θ*). Fills φ and returns (v*, ψ*, θ*, s, Ψ̂ drive,
    e_x, e_y, e_z, (χ̂_aᵀφ)_x, _y, _z, et_x, et_y, et_z), et the transform of ω."""
    ppc = buf[p + PPC * s] != 0.0
    et0, nu0, _ = transform(w0, z0)
    et1, nu1, _ = transform(w1, z1)
    et2, nu2, _ = transform(w2, z2)
    e0 = et0 if ppc else w0
    e1 = et1 if ppc else w1
    e2 = et2 if ppc else w2
    nu0 = nu0 if ppc else 1.0
    nu1 = nu1 if ppc else 1.0
    nu2 = nu2 if ppc else 1.0
    ss = 0.0
    o0 = 0.0
    o1 = 0.0
    o2 = 0.0
    for j in range(NN):
        q = p + (NODES + NB * j) * s
        f = node3(
            e0,
            e1,
            e2,
            buf[q + N_CENTRE * s],
            buf[q + (N_CENTRE + 1) * s],
            buf[q + (N_CENTRE + 2) * s],
            buf[q + N_GAIN * s],
        )
        buf[q + N_PHI * s] = f
        ss += f * f
        o0 += buf[q + N_ACTOR * s] * f
        o1 += buf[q + (N_ACTOR + 1) * s] * f
        o2 += buf[q + (N_ACTOR + 2) * s] * f
    ee = e0 * e0 + e1 * e1 + e2 * e2
    sa = ss * buf[p + IA2 * s]
    gain = buf[p + GC * s] + buf[p + PH * s] * sa
    # the actor term times its gain (exactly χ̂_aᵀφ at 1, exactly 0 at 0)
    g = buf[p + AG * s]
    o0 = o0 if g == 1.0 else (0.0 if g == 0.0 else o0 * g)
    o1 = o1 if g == 1.0 else (0.0 if g == 0.0 else o1 * g)
    o2 = o2 if g == 1.0 else (0.0 if g == 0.0 else o2 * g)
    ux = correction(e0, nu0, gain, o0, w0, zd0, z0, ppc)
    uy = correction(e1, nu1, gain, o1, w1, zd1, z1, ppc)
    uz = correction(e2, nu2, gain, o2, w2, zd2, z2, ppc)
    # the limits-aware law's braking bounds per axis of the leader's heading frame
    ch = buf[p + CH * s]
    sh = buf[p + SH * s]
    b_along = brake_speed(w0 * ch + w1 * sh, buf[p + BK1 * s], buf[p + BK3 * s])
    b_cross = brake_speed(-w0 * sh + w1 * ch, buf[p + (BK1 + 1) * s], buf[p + (BK3 + 1) * s])
    b_vert = brake_speed(w2, buf[p + (BK1 + 2) * s], buf[p + (BK3 + 2) * s])
    b_along += buf[p + BD * s]
    b_cross += buf[p + (BD + 1) * s]
    b_vert += buf[p + (BD + 2) * s]
    dv, dpsi, th_d = VELOCITY(buf, p, s, ux, uy, uz, b_along, b_cross, b_vert)
    v_cmd, psi_cmd, th_cmd = governed(
        buf[p + V * s],
        buf[p + PSI * s],
        buf[p + TH * s],
        dv,
        dpsi,
        th_d,
        buf[p + GV * s],
        buf[p + GPSI * s],
        buf[p + GTH * s],
    )
    return (v_cmd, psi_cmd, th_cmd, ss, ee * sa, e0, e1, e2, o0, o1, o2, et0, et1, et2)


@jit_internal
def slot(buf, p, s):
    """The slot flown now (rows SLOT) and the velocity it moves at (rows SV).

    In the world frame (FRAME 0) the slot is the offset OFF and moves with the leader
    (SV = the leader's velocity): the paper's constant offsets, bit for bit. In the
    leader's frame (FRAME 1) OFF = (forward, right, up) turns with the packet's course ψ_r,
    δ = (f cos ψ_r − r sin ψ_r, f sin ψ_r + r cos ψ_r, u), and moves at
    V_r + ψ̇_r (−δ_y, δ_x, 0): the feed-forward that leaves no steady error in a steady
    turn (ψ̇_r from the leader's path, rows LRATE). With pitch (FRAME 2) forward is the
    packet's velocity direction (cθ cψ, cθ sψ, sθ), up (−sθ cψ, −sθ sψ, cθ), and the slot
    also moves at θ̇_r (−δ_z cψ, −δ_z sψ, δ_x cψ + δ_y sψ) (θ̇_r: rows LPRATE). Selects,
    not branches: the lane loop stays one vector loop, and FRAME 0 and 1 keep their bits.
    """
    frame = buf[p + FRAME * s]
    leader = frame != 0.0
    pitched = frame == 2.0
    f = buf[p + OFF * s]
    r = buf[p + (OFF + 1) * s]
    u = buf[p + (OFF + 2) * s]
    ch = buf[p + CH * s]
    sh = buf[p + SH * s]
    lvx = buf[p + LVX * s]
    lvy = buf[p + LVY * s]
    lvz = buf[p + LVZ * s]
    hv = math.sqrt(lvx * lvx + lvy * lvy)
    sp = buf[p + (LEAD + 3) * s]  # the packet's speed, ‖(lvx, lvy, lvz)‖
    cth = hv / sp if sp > 0.0 else 1.0
    sth = lvz / sp if sp > 0.0 else 0.0
    fh = f * cth - u * sth if pitched else f
    tz = f * sth + u * cth if pitched else u
    tx = fh * ch - r * sh
    ty = fh * sh + r * ch
    sx = tx if leader else f
    sy = ty if leader else r
    rate = buf[p + LRATE * s]
    prate = buf[p + LPRATE * s] if pitched else 0.0
    buf[p + SLOT * s] = sx
    buf[p + (SLOT + 1) * s] = sy
    buf[p + (SLOT + 2) * s] = tz
    vx = lvx - rate * ty
    vy = lvy + rate * tx
    buf[p + SV * s] = (vx - prate * tz * ch if pitched else vx) if leader else lvx
    buf[p + (SV + 1) * s] = (vy - prate * tz * sh if pitched else vy) if leader else lvy
    buf[p + (SV + 2) * s] = lvz + prate * (tx * ch + ty * sh) if pitched else lvz


@jit_internal
def control(buf, p, s, t, kf, rate_limited, steady, dt):
    """Step 2: funnel, law, actuator limits, U, V and the metrics of sample kf (float k).

    The controller reads the position at rows MEASURED (MEAS with faults, else X) and the
    packet, the law is LAW, and the metrics use TRUE_ERROR's error (rows X…, TRUE_LEAD
    with faults; without, the measured one): the variant's choices (`configure`).
    """
    rho = buf[p + RHO * s]
    mu_inf = buf[p + MU_INF * s]
    ex = exp(-rho * t)
    slot(buf, p, s)
    mx = buf[p + MEASURED * s]
    my = buf[p + (MEASURED + 1) * s]
    mz = buf[p + (MEASURED + 2) * s]
    w0 = mx - buf[p + LEAD * s] - buf[p + SLOT * s]
    w1 = my - buf[p + (LEAD + 1) * s] - buf[p + (SLOT + 1) * s]
    w2 = mz - buf[p + (LEAD + 2) * s] - buf[p + (SLOT + 2) * s]
    # funnel (7) per axis
    dmu = (buf[p + MU0 * s] - mu_inf) * ex
    z0 = dmu + mu_inf
    zd0 = -rho * dmu
    dmu = (buf[p + (MU0 + 1) * s] - mu_inf) * ex
    z1 = dmu + mu_inf
    zd1 = -rho * dmu
    dmu = (buf[p + (MU0 + 2) * s] - mu_inf) * ex
    z2 = dmu + mu_inf
    zd2 = -rho * dmu
    (v_cmd, psi_cmd, th_cmd, ss, drive, e0, e1, e2, o0, o1, o2, et0, et1, et2) = LAW(
        buf, p, s, w0, w1, w2, z0, z1, z2, zd0, zd1, zd2
    )
    v_cmd, psi_cmd, th_cmd = limits_scalar(
        v_cmd,
        psi_cmd,
        th_cmd,
        buf[p + VC * s],
        buf[p + PC * s],
        buf[p + TC * s],
        rate_limited,
        buf[p + CVMIN * s],
        buf[p + CVMAX * s],
        buf[p + CPMAX * s],
        buf[p + RV * s],
        buf[p + RPSI * s],
        buf[p + RTH * s],
        dt,
    )
    buf[p + VC * s] = v_cmd
    buf[p + PC * s] = psi_cmd
    buf[p + TC * s] = th_cmd
    uu = velocity_error_sq(
        v_cmd, psi_cmd, th_cmd, buf[p + LVX * s], buf[p + LVY * s], buf[p + LVZ * s]
    )
    vcost = e0 * e0 + e1 * e1 + e2 * e2 + uu
    buf[p + SS * s] = ss
    buf[p + O * s] = o0
    buf[p + (O + 1) * s] = o1
    buf[p + (O + 2) * s] = o2
    buf[p + UU * s] = uu
    buf[p + VCOST * s] = vcost
    buf[p + DRIVE * s] = drive
    buf[p + ZE * s] = z0
    buf[p + (ZE + 1) * s] = z1
    buf[p + (ZE + 2) * s] = z2
    buf[p + E * s] = e0
    buf[p + (E + 1) * s] = e1
    buf[p + (E + 2) * s] = e2
    # metrics on the true error and its transform (the controller's when nothing differs)
    wt0, wt1, wt2, et0, et1, et2 = TRUE_ERROR(buf, p, s, w0, w1, w2, z0, z1, z2, et0, et1, et2)
    buf[p + W * s] = wt0
    buf[p + (W + 1) * s] = wt1
    buf[p + (W + 2) * s] = wt2
    _accumulate(
        buf,
        p + ACC * s,
        s,
        kf,
        steady,
        wt0,
        wt1,
        wt2,
        w0,
        w1,
        w2,
        z0,
        z1,
        z2,
        et0,
        et1,
        et2,
        mu_inf,
    )


@jit_internal
def _same_error(buf, p, s, w0, w1, w2, z0, z1, z2, et0, et1, et2):
    """Without faults the true error is the measured one: (ω, its transform) unchanged."""
    return w0, w1, w2, et0, et1, et2


@jit_internal
def _true_error(buf, p, s, w0, w1, w2, z0, z1, z2, et0, et1, et2):
    """With faults: the true error ω (rows X …, TRUE_LEAD) and its transform."""
    wt0 = buf[p + X * s] - buf[p + TRUE_LEAD * s] - buf[p + SLOT * s]
    wt1 = buf[p + Y * s] - buf[p + (TRUE_LEAD + 1) * s] - buf[p + (SLOT + 1) * s]
    wt2 = buf[p + Z * s] - buf[p + (TRUE_LEAD + 2) * s] - buf[p + (SLOT + 2) * s]
    return wt0, wt1, wt2, transform(wt0, z0)[0], transform(wt1, z1)[0], transform(wt2, z2)[0]


@jit_internal
def _accumulate(
    buf, a, s, kf, steady, wt0, wt1, wt2, w0, w1, w2, z0, z1, z2, et0, et1, et2, mu_inf
):
    """The metric sums of one sample into the accumulator rows starting at a."""
    w2s, was, e2s, eas, q2s, qas, rmax, rmax_m, viol, bad = error_terms(
        wt0,
        wt1,
        wt2,
        w0,
        w1,
        w2,
        z0,
        z1,
        z2,
        et0,
        et1,
        et2,
        mu_inf,
        buf[a + L.A_MAX_RATIO * s],
        buf[a + L.A_MAX_RATIO_MEAS * s],
    )
    buf[a + L.A_MAX_RATIO * s] = rmax
    buf[a + L.A_MAX_RATIO_MEAS * s] = rmax_m
    buf[a + L.A_W2 * s] += w2s
    buf[a + L.A_WABS * s] += was
    buf[a + L.A_E2 * s] += e2s
    buf[a + L.A_EABS * s] += eas
    buf[a + L.A_Q2 * s] += q2s
    buf[a + L.A_QABS * s] += qas
    buf[a + L.A_N * s] += 1.0
    if steady:
        buf[a + L.A_STEADY * s] += w2s
        buf[a + (L.A_STEADY + 1) * s] += was
        buf[a + (L.A_STEADY + 2) * s] += e2s
        buf[a + (L.A_STEADY + 3) * s] += eas
        buf[a + (L.A_STEADY + 4) * s] += q2s
        buf[a + (L.A_STEADY + 5) * s] += qas
        buf[a + L.A_N_STEADY * s] += 1.0
    nv = buf[a + L.A_VIOL * s]
    buf[a + L.A_VIOL * s] = nv + 1.0 if viol else nv
    lb = buf[a + L.A_LAST_BAD * s]
    buf[a + L.A_LAST_BAD * s] = kf if bad else lb


@jit_internal
def learn(buf, p, s, dt):
    """Step 4a: energy and cost integrals, adaptive law (28) and the exact learning step
    of laws (21), (23) for φ held (`ppcrl.core.actor_critic`)."""
    a = p + ACC * s
    buf[a + L.A_ENERGY * s] += buf[p + UU * s] * dt
    buf[a + L.A_COST * s] += buf[p + VCOST * s] * dt
    buf[p + PH * s] = adaptive_step(
        buf[p + PH * s], buf[p + DRIVE * s], buf[p + GB * s], dt, buf[p + DECAY * s]
    )
    ss = buf[p + SS * s]
    move = not ss <= 0.0
    ea, ec, inv = learn_factors(ss, buf[p + KA * s], buf[p + KC * s], dt)
    a0 = 0.0
    a1 = 0.0
    a2 = 0.0
    c0 = 0.0
    c1 = 0.0
    c2 = 0.0
    for j in range(NN):
        q = p + (NODES + NB * j) * s
        f = buf[q + N_PHI * s]
        a0 += f * buf[q + N_ACTOR * s]
        a1 += f * buf[q + (N_ACTOR + 1) * s]
        a2 += f * buf[q + (N_ACTOR + 2) * s]
        c0 += f * buf[q + N_CRITIC * s]
        c1 += f * buf[q + (N_CRITIC + 1) * s]
        c2 += f * buf[q + (N_CRITIC + 2) * s]
    da0, dc0 = _learn_delta(a0, c0, inv, ea, ec)
    da1, dc1 = _learn_delta(a1, c1, inv, ea, ec)
    da2, dc2 = _learn_delta(a2, c2, inv, ea, ec)
    for j in range(NN):
        q = p + (NODES + NB * j) * s
        f = buf[q + N_PHI * s]
        for c in range(3):
            da = da0 if c == 0 else (da1 if c == 1 else da2)
            dc = dc0 if c == 0 else (dc1 if c == 1 else dc2)
            wa = buf[q + (N_ACTOR + c) * s]
            wc = buf[q + (N_CRITIC + c) * s]
            buf[q + (N_ACTOR + c) * s] = wa + f * da if move else wa
            buf[q + (N_CRITIC + c) * s] = wc + f * dc if move else wc


@jit_internal
def plant_step(buf, p, s, dt, d0, dm, d1):
    """Step 4b, the first-order plant: one RK4 step of (1)–(2) with the command (rows
    VC, PC, TC) held and the disturbance at rows d0, dm, d1 (t, t + dt/2, t + dt); then
    the finiteness probe (state and Ψ̂) into row FIN. The plant's limits (rows PACC, PLAT,
    PQ; inf: none) bound v̇, ψ̇ (by g tan φ_max over the step's starting speed) and θ̇."""
    limits = (
        buf[p + PACC * s],
        buf[p + PLAT * s] / max(buf[p + V * s], 1e-3),
        buf[p + PQ * s],
    )
    nx, ny, nz, nv, npsi, nth = follower_rk4(
        buf[p + X * s],
        buf[p + Y * s],
        buf[p + Z * s],
        buf[p + V * s],
        buf[p + PSI * s],
        buf[p + TH * s],
        buf[p + VC * s],
        buf[p + PC * s],
        buf[p + TC * s],
        buf[p + ETA * s],
        buf[p + (ETA + 1) * s],
        buf[p + (ETA + 2) * s],
        dt,
        buf[p + d0 * s],
        buf[p + (d0 + 1) * s],
        buf[p + (d0 + 2) * s],
        buf[p + dm * s],
        buf[p + (dm + 1) * s],
        buf[p + (dm + 2) * s],
        buf[p + d1 * s],
        buf[p + (d1 + 1) * s],
        buf[p + (d1 + 2) * s],
        limits,
    )
    buf[p + X * s] = nx
    buf[p + Y * s] = ny
    buf[p + Z * s] = nz
    buf[p + V * s] = nv
    buf[p + PSI * s] = npsi
    buf[p + TH * s] = nth
    buf[p + FIN * s] = nx + ny + nz + nv + npsi + nth + buf[p + PH * s]


@jit_internal
def log_sample(buf, p, s, LOG, j, i):
    """Step 3: sample j of the time series of agent i (LOG rows of `ppcrl.core.layout`)."""
    for c in range(6):
        LOG[j, L.LOG_STATE + c, i] = buf[p + (X + c) * s]
    LOG[j, L.LOG_CMD, i] = buf[p + VC * s]
    LOG[j, L.LOG_CMD + 1, i] = buf[p + PC * s]
    LOG[j, L.LOG_CMD + 2, i] = buf[p + TC * s]
    na = 0.0
    nc = 0.0
    for jj in range(NN):
        q = p + (NODES + NB * jj) * s
        sa = 0.0
        sc = 0.0
        for c in range(3):
            wa = buf[q + (N_ACTOR + c) * s]
            wc = buf[q + (N_CRITIC + c) * s]
            na += wa * wa
            nc += wc * wc
            sa += wa
            sc += wc
        LOG[j, L.NLOG_FIXED + jj, i] = sa / 3.0
        LOG[j, L.NLOG_FIXED + NN + jj, i] = sc / 3.0
    for c in range(3):
        LOG[j, L.LOG_OMEGA + c, i] = buf[p + (W + c) * s]
        LOG[j, L.LOG_ZETA + c, i] = buf[p + (ZE + c) * s]
        LOG[j, L.LOG_E + c, i] = buf[p + (E + c) * s]
    LOG[j, L.LOG_PSI_HAT, i] = buf[p + PH * s]
    LOG[j, L.LOG_ACTOR_NORM, i] = math.sqrt(na)
    LOG[j, L.LOG_CRITIC_NORM, i] = math.sqrt(nc)
    LOG[j, L.LOG_COST, i] = buf[p + VCOST * s]
    o0 = buf[p + O * s]
    o1 = buf[p + (O + 1) * s]
    o2 = buf[p + (O + 2) * s]
    LOG[j, L.LOG_ACTOR_OUT, i] = math.sqrt(o0 * o0 + o1 * o1 + o2 * o2)


#: the defaults of a variant's choices (`configure`): the position law, no faults, no filter
LAW = _position_law
TRUE_ERROR = _same_error
VELOCITY = _plain_velocity
