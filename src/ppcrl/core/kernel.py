"""The batched closed loop: every follower of every run advanced by one compiled program.

`advance` moves steps k0 … k1−1 (k = n is an evaluation-only sample: metrics and logs of
the final state, no integration). Per step: (1) per run, record the leader history and
the exact minimum separation; (2) per agent, leader packet (delay, loss), measurement
(noise, bias, drift, delay), funnel, control law, actuator limits, metrics on the *true*
error, logging, learning laws and one RK4 plant step; (3) per run, divergence check,
leader RK4 step and gust update.

Runs never interact, so the loop order is: groups of consecutive runs (`run_groups`)
outside, steps inside. A group's state stays in cache for a whole chunk of steps; the
driver runs disjoint sets of groups on several threads (the kernel releases the GIL), and
neither the grouping, the chunking nor the thread count can change a single bit.
`kernel_for` gives variants compiled without the fault code or the literal law, which
compute the same bits as the general one on the batches they accept.

Values that every follower of a run computes from the same inputs (leader velocity and
heading, funnel decay, Ψ̂ decay) are computed once per run and step and reused only when
the follower's inputs are bitwise equal to the run's, and the metrics reuse the
controller's transformed error when the measured error equals the true
one, so the fast path gives exactly the bits of the straightforward one.
"""

import math
import types

import numpy as np
from numba import njit

from ppcrl.core import layout as L
from ppcrl.core.actor_critic import adaptive_step, learn_step_at
from ppcrl.core.controller import (
    control_literal,
    control_position,
    leader_velocity,
    limits_scalar,
    velocity_error_sq,
)
from ppcrl.core.disturbance import additive
from ppcrl.core.funnel import transform
from ppcrl.core.jit import LeanCompiler
from ppcrl.core.libm import exp, sin, sincos
from ppcrl.core.plant import follower_rk4, leader_rk4
from ppcrl.core.rng import normal, uniform
from ppcrl.core.sample import error_terms

#: Compile-time switches of the kernel variants (see `kernel_for`): a variant without
#: faults or without the literal law leaves that code (and its compilation) out.
WITH_FAULTS = True
WITH_LITERAL = True

# per-run values shared by the followers of a run within one step (RC rows)
C_LVX, C_LVY, C_LVZ, C_CH, C_SH, C_RHO, C_EX, C_B, C_DECAY = range(9)
NRC = 9


def _advance(k0, k1, n, dt, steady_from, log_every, sep_every, sep_exact,
             params, state, acc, logs, groups):  # type: ignore[no-untyped-def]
    P, IP, RP, RIP, SEG, centres, widths = params
    S, CA, CC, PH, CMD, DRIFT, PKT, ALIVE, MH, LS, GUST, LH, RW = state
    ACC, RACC = acc
    LOG, LLOG = logs
    Dl = LH.shape[0]
    Dm = MH.shape[0]
    nodes = centres.shape[0]
    for g in range(groups.shape[0] - 1):
        g0 = groups[g]
        g1 = groups[g + 1]
        a_lo = RIP[L.R_FIRST, g0]
        a_hi = RIP[L.R_FIRST, g1 - 1] + RIP[L.R_COUNT, g1 - 1]
        # group-local scratch (a few doubles; no per-agent scratch)
        RC = np.empty((NRC, g1 - g0))
        phi = np.empty(nodes)
        ev = np.empty(6)
        lead = np.empty(6)
        wv = np.empty(3)
        zv = np.empty(3)
        zd = np.empty(3)
        out = np.empty(3)
        for k in range(k0, k1):
            t = k * dt
            # ---- (1) per run: leader history, wind, exact separation, leader log, shared values
            for r in range(g0, g1):
                if RACC[L.R_DIV_STEP, r] >= 0:
                    continue
                for c in range(6):
                    LH[k % Dl, c, r] = LS[c, r]
                for h in range(3):
                    th_ = t + 0.5 * dt * h
                    for ax in range(3):
                        w = RP[L.WIND + ax, r] + GUST[ax, r]
                        if WITH_FAULTS and RP[L.GUST_A + ax, r] != 0.0:
                            w += RP[L.GUST_A + ax, r] * sin(
                                2.0 * math.pi * RP[L.GUST_F, r] * th_)
                        RW[3 * h + ax, r] = w
                if log_every > 0 and k % log_every == 0:
                    for c in range(6):
                        LLOG[k // log_every, c, r] = LS[c, r]
                first = RIP[L.R_FIRST, r]
                last = first + RIP[L.R_COUNT, r]
                if sep_exact and k % sep_every == 0:
                    # min of squared distances, one square root (sqrt is monotonic and
                    # correctly rounded: exactly the minimum distance)
                    best2 = math.inf
                    for a in range(first, last):
                        if ALIVE[a] != 1.0 or t >= P[L.LOST_AT, a]:
                            continue
                        for b in range(a + 1, last):
                            if ALIVE[b] != 1.0 or t >= P[L.LOST_AT, b]:
                                continue
                            dx = S[0, a] - S[0, b]
                            dy = S[1, a] - S[1, b]
                            dz = S[2, a] - S[2, b]
                            best2 = min(best2, dx * dx + dy * dy + dz * dz)
                    RACC[L.R_SEP_MIN, r] = min(RACC[L.R_SEP_MIN, r], math.sqrt(best2))
                # values every follower of the run computes identically from the same inputs
                rc = r - g0
                lvx, lvy, lvz = leader_velocity(LS[3, r], LS[4, r], LS[5, r])
                RC[C_LVX, rc] = lvx
                RC[C_LVY, rc] = lvy
                RC[C_LVZ, rc] = lvz
                sh, ch = sincos(LS[4, r])
                RC[C_CH, rc] = ch
                RC[C_SH, rc] = sh
                if last > first:
                    rho = P[L.RHO, first]
                    b = P[L.GAIN_B, first]
                    RC[C_RHO, rc] = rho
                    RC[C_EX, rc] = exp(-rho * t)
                    RC[C_B, rc] = b
                    RC[C_DECAY, rc] = exp(-b * dt)
            # ---- (2) per agent
            for i in range(a_lo, a_hi):
                r = IP[L.RUN, i]
                if RACC[L.R_DIV_STEP, r] >= 0 or ALIVE[i] != 1.0:
                    continue
                if t >= P[L.LOST_AT, i]:
                    ALIVE[i] = 0.0
                    ACC[L.A_LOST_T, i] = t
                    continue
                rc = r - g0
                key = IP[L.KEY, i]
                kind = IP[L.KIND, i]
                # leader packet: delayed source, held when lost
                dl = IP[L.LEAD_DELAY, i]
                ks = k - dl if k >= dl else 0
                received = True
                if WITH_FAULTS and P[L.LOSS_P, i] > 0.0 and k > 0:
                    received = uniform(key, k, 1) >= P[L.LOSS_P, i]
                if received:
                    for c in range(6):
                        PKT[c, i] = LH[ks % Dl, c, r]
                    PKT[6, i] = ks * dt
                l0 = PKT[0, i]
                l1 = PKT[1, i]
                l2 = PKT[2, i]
                l3 = PKT[3, i]
                l4 = PKT[4, i]
                l5 = PKT[5, i]
                if WITH_FAULTS and IP[L.EXTRAP, i] == 1:
                    age = t - PKT[6, i]
                    sth, cth = sincos(l5)
                    spsi, cpsi = sincos(l4)
                    l0 += age * l3 * cth * cpsi
                    l1 += age * l3 * cth * spsi
                    l2 += age * l3 * sth
                # leader velocity and heading: the run's values when the packet is current
                if l3 == LS[3, r] and l4 == LS[4, r] and l5 == LS[5, r]:
                    lvx = RC[C_LVX, rc]
                    lvy = RC[C_LVY, rc]
                    lvz = RC[C_LVZ, rc]
                    ch = RC[C_CH, rc]
                    sh = RC[C_SH, rc]
                else:
                    lvx, lvy, lvz = leader_velocity(l3, l4, l5)
                    sh, ch = sincos(l4)
                # measurement of own position
                x = S[0, i]
                y = S[1, i]
                z = S[2, i]
                mx = x
                my = y
                mz = z
                if WITH_FAULTS and IP[L.MEAS_ON, i] == 1:
                    if P[L.DRIFT_SD, i] > 0.0:
                        dec = exp(-dt / P[L.DRIFT_TAU, i])
                        sd = P[L.DRIFT_SD, i] * math.sqrt(1.0 - dec * dec)
                        for ax in range(3):
                            DRIFT[ax, i] = DRIFT[ax, i] * dec + sd * normal(key, k, 10 + ax)
                    sig = P[L.NOISE_SD, i]
                    mx = x + P[L.BIAS, i] + DRIFT[0, i]
                    my = y + P[L.BIAS + 1, i] + DRIFT[1, i]
                    mz = z + P[L.BIAS + 2, i] + DRIFT[2, i]
                    if sig > 0.0:
                        mx += sig * normal(key, k, 20)
                        my += sig * normal(key, k, 21)
                        mz += sig * normal(key, k, 22)
                    dm = IP[L.MEAS_DELAY, i]
                    if dm > 0:
                        MH[k % Dm, 0, i] = mx
                        MH[k % Dm, 1, i] = my
                        MH[k % Dm, 2, i] = mz
                        km = (k - dm if k >= dm else 0) % Dm
                        mx = MH[km, 0, i]
                        my = MH[km, 1, i]
                        mz = MH[km, 2, i]
                w0 = mx - l0 - P[L.OFF, i]
                w1 = my - l1 - P[L.OFF + 1, i]
                w2 = mz - l2 - P[L.OFF + 2, i]
                # funnel (7)
                rho = P[L.RHO, i]
                mu_inf = P[L.MU_INF, i]
                ex = RC[C_EX, rc] if rho == RC[C_RHO, rc] else exp(-rho * t)
                dmu = (P[L.MU0, i] - mu_inf) * ex
                z0 = dmu + mu_inf
                zd0 = -rho * dmu
                dmu = (P[L.MU0 + 1, i] - mu_inf) * ex
                z1 = dmu + mu_inf
                zd1 = -rho * dmu
                dmu = (P[L.MU0 + 2, i] - mu_inf) * ex
                z2 = dmu + mu_inf
                zd2 = -rho * dmu
                v = S[3, i]
                psi = S[4, i]
                th = S[5, i]
                if WITH_LITERAL and kind == L.LITERAL:
                    wv[0] = w0
                    wv[1] = w1
                    wv[2] = w2
                    zv[0] = z0
                    zv[1] = z1
                    zv[2] = z2
                    zd[0] = zd0
                    zd[1] = zd1
                    zd[2] = zd2
                    lead[0] = l0
                    lead[1] = l1
                    lead[2] = l2
                    lead[3] = l3
                    lead[4] = l4
                    lead[5] = l5
                    v_cmd, psi_cmd, th_cmd, s, drive = control_literal(
                        wv, zv, lead, v, psi, th, PH[i], CA[:, :, i], centres, widths, P, i, ev,
                        phi, out)
                    e0 = ev[0]
                    e1 = ev[1]
                    e2 = ev[2]
                    o0 = out[0]
                    o1 = out[1]
                    o2 = out[2]
                else:
                    v_cmd, psi_cmd, th_cmd, s, drive, e0, e1, e2, o0, o1, o2 = control_position(
                        kind, w0, w1, w2, z0, z1, z2, zd0, zd1, zd2, lvx, lvy, lvz, ch, sh,
                        l3, v, psi, PH[i], CA, i, centres, widths, P, i, phi)
                # actuator saturation and rate limits
                v_cmd, psi_cmd, th_cmd = limits_scalar(
                    v_cmd, psi_cmd, th_cmd, CMD[0, i], CMD[1, i], CMD[2, i], k > 0,
                    P[L.CMD_V_MIN, i], P[L.CMD_V_MAX, i], P[L.CMD_PITCH_MAX, i],
                    P[L.RATE_V, i], P[L.RATE_PSI, i], P[L.RATE_TH, i], dt)
                CMD[0, i] = v_cmd
                CMD[1, i] = psi_cmd
                CMD[2, i] = th_cmd
                # U: commanded velocity minus the leader velocity the controller used (m/s)
                uu = velocity_error_sq(v_cmd, psi_cmd, th_cmd, lvx, lvy, lvz)
                vcost = e0 * e0 + e1 * e1 + e2 * e2 + uu
                # metrics on the true error (e reused when the measured error is the true one)
                wt0 = S[0, i] - LS[0, r] - P[L.OFF, i]
                wt1 = S[1, i] - LS[1, r] - P[L.OFF + 1, i]
                wt2 = S[2, i] - LS[2, r] - P[L.OFF + 2, i]
                ppc = kind != L.NO_PPC
                et0 = e0 if wt0 == w0 and ppc else transform(wt0, z0)[0]
                et1 = e1 if wt1 == w1 and ppc else transform(wt1, z1)[0]
                et2 = e2 if wt2 == w2 and ppc else transform(wt2, z2)[0]
                w2s, was, e2s, eas, q2s, qas, rmax, rmax_m, viol, bad = error_terms(
                    wt0, wt1, wt2, w0, w1, w2, z0, z1, z2, et0, et1, et2, mu_inf,
                    ACC[L.A_MAX_RATIO, i], ACC[L.A_MAX_RATIO_MEAS, i])
                ACC[L.A_MAX_RATIO, i] = rmax
                ACC[L.A_MAX_RATIO_MEAS, i] = rmax_m
                ACC[L.A_W2, i] += w2s
                ACC[L.A_WABS, i] += was
                ACC[L.A_E2, i] += e2s
                ACC[L.A_EABS, i] += eas
                ACC[L.A_Q2, i] += q2s
                ACC[L.A_QABS, i] += qas
                ACC[L.A_N, i] += 1.0
                if k >= steady_from:
                    ACC[L.A_STEADY, i] += w2s
                    ACC[L.A_STEADY + 1, i] += was
                    ACC[L.A_STEADY + 2, i] += e2s
                    ACC[L.A_STEADY + 3, i] += eas
                    ACC[L.A_STEADY + 4, i] += q2s
                    ACC[L.A_STEADY + 5, i] += qas
                    ACC[L.A_N_STEADY, i] += 1.0
                if viol:
                    ACC[L.A_VIOL, i] += 1.0
                if bad:
                    ACC[L.A_LAST_BAD, i] = k
                if log_every > 0 and k % log_every == 0:
                    j = k // log_every
                    LOG[j, 0, i] = x
                    LOG[j, 1, i] = y
                    LOG[j, 2, i] = z
                    LOG[j, 3, i] = v
                    LOG[j, 4, i] = psi
                    LOG[j, 5, i] = th
                    LOG[j, 6, i] = v_cmd
                    LOG[j, 7, i] = psi_cmd
                    LOG[j, 8, i] = th_cmd
                    na = 0.0
                    nc = 0.0
                    for jj in range(nodes):
                        sa = 0.0
                        sc = 0.0
                        for c in range(3):
                            na += CA[jj, c, i] * CA[jj, c, i]
                            nc += CC[jj, c, i] * CC[jj, c, i]
                            sa += CA[jj, c, i]
                            sc += CC[jj, c, i]
                        LOG[j, L.NLOG_FIXED + jj, i] = sa / 3.0
                        LOG[j, L.NLOG_FIXED + nodes + jj, i] = sc / 3.0
                    LOG[j, 9, i] = S[0, i] - LS[0, r] - P[L.OFF, i]
                    LOG[j, 10, i] = S[1, i] - LS[1, r] - P[L.OFF + 1, i]
                    LOG[j, 11, i] = S[2, i] - LS[2, r] - P[L.OFF + 2, i]
                    LOG[j, 12, i] = z0
                    LOG[j, 13, i] = z1
                    LOG[j, 14, i] = z2
                    LOG[j, 15, i] = e0
                    LOG[j, 16, i] = e1
                    LOG[j, 17, i] = e2
                    LOG[j, 18, i] = PH[i]
                    LOG[j, 19, i] = math.sqrt(na)
                    LOG[j, 20, i] = math.sqrt(nc)
                    LOG[j, 21, i] = vcost
                    LOG[j, 22, i] = math.sqrt(o0 * o0 + o1 * o1 + o2 * o2)
                if k >= n:
                    continue
                ACC[L.A_ENERGY, i] += uu * dt
                ACC[L.A_COST, i] += vcost * dt
                # learning laws (21), (23) and adaptive law (28), φ held over the step
                learn_step_at(phi, s, CA, CC, i, P[L.K_A, i], P[L.K_C, i], dt)
                b = P[L.GAIN_B, i]
                decay = RC[C_DECAY, rc] if b == RC[C_B, rc] else exp(-b * dt)
                PH[i] = adaptive_step(PH[i], drive, b, dt, decay)
                # plant (1)-(2) by RK4 with the command held
                d0x = RW[0, r]
                d0y = RW[1, r]
                d0z = RW[2, r]
                dmx = RW[3, r]
                dmy = RW[4, r]
                dmz = RW[5, r]
                d1x = RW[6, r]
                d1y = RW[7, r]
                d1z = RW[8, r]
                if WITH_FAULTS and IP[L.DIST_ON, i] == 1:
                    q0, q1, q2 = additive(P, i, t)
                    d0x += q0
                    d0y += q1
                    d0z += q2
                    q0, q1, q2 = additive(P, i, t + 0.5 * dt)
                    dmx += q0
                    dmy += q1
                    dmz += q2
                    q0, q1, q2 = additive(P, i, t + dt)
                    d1x += q0
                    d1y += q1
                    d1z += q2
                nx, ny, nz, nv, npsi, nth = follower_rk4(
                    x, y, z, v, psi, th, v_cmd, psi_cmd, th_cmd,
                    P[L.ETA, i], P[L.ETA + 1, i], P[L.ETA + 2, i], dt,
                    d0x, d0y, d0z, dmx, dmy, dmz, d1x, d1y, d1z,
                )  # fmt: skip
                S[0, i] = nx
                S[1, i] = ny
                S[2, i] = nz
                S[3, i] = nv
                S[4, i] = npsi
                S[5, i] = nth
                fin = nx + ny + nz + nv + npsi + nth + PH[i]
                if not math.isfinite(fin):
                    ALIVE[i] = -1.0
            if k >= n:
                continue
            # ---- (3) per run: divergence, leader step, gust update
            for r in range(g0, g1):
                if RACC[L.R_DIV_STEP, r] >= 0:
                    continue
                first = RIP[L.R_FIRST, r]
                for a in range(first, first + RIP[L.R_COUNT, r]):
                    if ALIVE[a] == -1.0:
                        RACC[L.R_DIV_STEP, r] = k + 1
                seg = 0
                for sidx in range(RIP[L.R_NSEG, r]):
                    if SEG[sidx, L.SEG_START, r] <= t + 1e-9:
                        seg = sidx
                nx, ny, nz, nv, npsi, nth = leader_rk4(
                    LS[0, r], LS[1, r], LS[2, r], LS[3, r], LS[4, r], LS[5, r],
                    SEG[seg, L.SEG_SPEED, r], SEG[seg, L.SEG_RATE, r], SEG[seg, L.SEG_PITCH, r],
                    RP[L.LEAD_KV, r], RP[L.LEAD_KTH, r], dt,
                )  # fmt: skip
                LS[0, r] = nx
                LS[1, r] = ny
                LS[2, r] = nz
                LS[3, r] = nv
                LS[4, r] = npsi
                LS[5, r] = nth
                tau = RP[L.TURB_TAU, r]
                if WITH_FAULTS and tau > 0.0:
                    dec = exp(-dt / tau)
                    for ax in range(3):
                        sd = RP[L.TURB_SD + ax, r] * math.sqrt(1.0 - dec * dec)
                        GUST[ax, r] = GUST[ax, r] * dec + sd * normal(RIP[L.R_KEY, r], k, 30 + ax)


def _variant(faults: bool, literal: bool):  # type: ignore[no-untyped-def]
    """A compiled copy of `_advance` with the switches fixed, under its own name.

    Each variant has its own name so that it has its own entry in Numba's on-disk cache
    (which is keyed by the Python function, not by its globals or compilation flags).
    """
    name = f"advance_f{int(faults)}l{int(literal)}"
    glb = dict(_advance.__globals__)
    glb["WITH_FAULTS"] = faults
    glb["WITH_LITERAL"] = literal
    fn = types.FunctionType(_advance.__code__, glb, name)
    fn.__qualname__ = name
    fn.__doc__ = _advance.__doc__
    return njit(cache=True, nogil=True, error_model="numpy",  # type: ignore[call-overload]
                pipeline_class=LeanCompiler)(fn)


#: (faults, literal) → kernel; each compiles on first use only.
KERNELS = {(f, lit): _variant(f, lit) for f in (False, True) for lit in (False, True)}


def kernel_for(faults: bool, literal: bool):  # type: ignore[no-untyped-def]
    """The kernel variant for a batch with/without faults and the literal law."""
    return KERNELS[(bool(faults), bool(literal))]


#: The general kernel (every feature), kept under its historical name.
advance_serial = KERNELS[(True, True)]


def run_groups(first: np.ndarray, count: np.ndarray, target: int) -> np.ndarray:
    """Boundaries [g0, g1) of groups of consecutive runs holding about `target` agents each.

    Runs are independent, so the kernel advances each group over a whole chunk of steps
    while its state stays in cache, and groups run in parallel. The grouping never changes
    any result: it only orders independent work.
    """
    bounds = [0]
    acc = 0
    for r in range(count.shape[0]):
        acc += int(count[r])
        if acc >= target and r + 1 < count.shape[0]:
            bounds.append(r + 1)
            acc = 0
    bounds.append(int(count.shape[0]))
    return np.array(bounds, dtype=np.int64)
