"""The batched closed loop: every follower of every run advanced by one array program.

`advance` moves steps k0 … k1−1 (k = n is an evaluation-only sample: metrics and logs of
the final state, no integration). Per step: (1) per run, record the leader history and
the exact minimum separation; (2) per agent, leader packet (delay, loss), measurement
(noise, bias, drift, delay), funnel, control law, actuator limits, metrics on the *true*
error, logging, learning laws and one RK4 plant step; (3) per run, divergence check,
leader RK4 step and gust update. Agents and runs are independent within a phase, so the
parallel build (`prange`) gives the same bits as the serial one.
"""

import math

import numpy as np
from numba import njit, prange

from ppcrl.core import layout as L
from ppcrl.core.actor_critic import adaptive_step, learn_step
from ppcrl.core.controller import control
from ppcrl.core.disturbance import additive
from ppcrl.core.frame import wrap
from ppcrl.core.plant import follower_rk4, leader_rk4
from ppcrl.core.rng import normal, uniform

# scratch rows per agent (SCR): e (6), leader (6), ω (3), ζ (3), ζ̇ (3), out (3), φ (L)
S_E, S_LEAD, S_W, S_Z, S_ZD, S_OUT, S_PHI = 0, 6, 12, 15, 18, 21, 24
NSCR_FIXED = 24


def _advance(k0, k1, n, dt, steady_from, log_every, sep_every, sep_exact,  # noqa: C901
             params, state, acc, logs):  # type: ignore[no-untyped-def]
    P, IP, RP, RIP, SEG, centres, widths = params
    S, CA, CC, PH, CMD, DRIFT, PKT, ALIVE, MH, LS, GUST, LH, RW, SCR = state
    ACC, RACC = acc
    LOG, LLOG = logs
    N = S.shape[1]
    R = LS.shape[1]
    Dl = LH.shape[0]
    Dm = MH.shape[0]
    nodes = centres.shape[0]
    for k in range(k0, k1):
        t = k * dt
        # ---- (1) per run: leader history, wind samples, exact separation, leader log
        for r in prange(R):
            if RACC[L.R_DIV_STEP, r] >= 0:
                continue
            for c in range(6):
                LH[k % Dl, c, r] = LS[c, r]
            for h in range(3):
                th_ = t + 0.5 * dt * h
                for ax in range(3):
                    w = RP[L.WIND + ax, r] + GUST[ax, r]
                    if RP[L.GUST_A + ax, r] != 0.0:
                        w += RP[L.GUST_A + ax, r] * math.sin(2.0 * math.pi * RP[L.GUST_F, r] * th_)
                    RW[3 * h + ax, r] = w
            if log_every > 0 and k % log_every == 0:
                for c in range(6):
                    LLOG[k // log_every, c, r] = LS[c, r]
            if sep_exact and k % sep_every == 0:
                first = RIP[L.R_FIRST, r]
                last = first + RIP[L.R_COUNT, r]
                best = RACC[L.R_SEP_MIN, r]
                for a in range(first, last):
                    if ALIVE[a] != 1.0:
                        continue
                    for b in range(a + 1, last):
                        if ALIVE[b] != 1.0:
                            continue
                        dx = S[0, a] - S[0, b]
                        dy = S[1, a] - S[1, b]
                        dz = S[2, a] - S[2, b]
                        d = math.sqrt(dx * dx + dy * dy + dz * dz)
                        best = min(best, d)
                RACC[L.R_SEP_MIN, r] = best
        # ---- (2) per agent
        for i in prange(N):
            r = IP[L.RUN, i]
            if RACC[L.R_DIV_STEP, r] >= 0 or ALIVE[i] != 1.0:
                continue
            if t >= P[L.LOST_AT, i]:
                ALIVE[i] = 0.0
                ACC[L.A_LOST_T, i] = t
                continue
            key = IP[L.KEY, i]
            kind = IP[L.KIND, i]
            lead = SCR[S_LEAD:S_LEAD + 6, i]
            wv = SCR[S_W:S_W + 3, i]
            zv = SCR[S_Z:S_Z + 3, i]
            zd = SCR[S_ZD:S_ZD + 3, i]
            ev = SCR[S_E:S_E + 6, i]
            out = SCR[S_OUT:S_OUT + 3, i]
            phi = SCR[S_PHI:S_PHI + nodes, i]
            # leader packet: delayed source, held when lost
            dl = IP[L.LEAD_DELAY, i]
            ks = k - dl if k >= dl else 0
            received = True
            if P[L.LOSS_P, i] > 0.0 and k > 0:
                received = uniform(key, k, 1) >= P[L.LOSS_P, i]
            if received:
                for c in range(6):
                    PKT[c, i] = LH[ks % Dl, c, r]
                PKT[6, i] = ks * dt
            for c in range(6):
                lead[c] = PKT[c, i]
            if IP[L.EXTRAP, i] == 1:
                age = t - PKT[6, i]
                cth = math.cos(lead[5])
                lead[0] += age * lead[3] * cth * math.cos(lead[4])
                lead[1] += age * lead[3] * cth * math.sin(lead[4])
                lead[2] += age * lead[3] * math.sin(lead[5])
            # measurement of own position
            x = S[0, i]
            y = S[1, i]
            z = S[2, i]
            mx = x
            my = y
            mz = z
            if IP[L.MEAS_ON, i] == 1:
                if P[L.DRIFT_SD, i] > 0.0:
                    dec = math.exp(-dt / P[L.DRIFT_TAU, i])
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
            wv[0] = mx - lead[0] - P[L.OFF, i]
            wv[1] = my - lead[1] - P[L.OFF + 1, i]
            wv[2] = mz - lead[2] - P[L.OFF + 2, i]
            # funnel (7)
            rho = P[L.RHO, i]
            mu_inf = P[L.MU_INF, i]
            ex = math.exp(-rho * t)
            for ax in range(3):
                dmu = (P[L.MU0 + ax, i] - mu_inf) * ex
                zv[ax] = dmu + mu_inf
                zd[ax] = -rho * dmu
            v = S[3, i]
            psi = S[4, i]
            th = S[5, i]
            ca = CA[:, :, i]
            v_cmd, psi_cmd, th_cmd, s, drive = control(
                kind, wv, zv, zd, lead, v, psi, th, PH[i], ca, centres, widths, P, i, ev, phi, out
            )
            # actuator saturation and rate limits
            v_cmd = min(max(v_cmd, P[L.CMD_V_MIN, i]), P[L.CMD_V_MAX, i])
            th_cmd = min(max(th_cmd, -P[L.CMD_PITCH_MAX, i]), P[L.CMD_PITCH_MAX, i])
            if k > 0:
                lim = P[L.RATE_V, i] * dt
                v_cmd = CMD[0, i] + min(max(v_cmd - CMD[0, i], -lim), lim)
                lim = P[L.RATE_PSI, i] * dt
                psi_cmd = CMD[1, i] + min(max(wrap(psi_cmd - CMD[1, i]), -lim), lim)
                lim = P[L.RATE_TH, i] * dt
                th_cmd = CMD[2, i] + min(max(th_cmd - CMD[2, i], -lim), lim)
            CMD[0, i] = v_cmd
            CMD[1, i] = psi_cmd
            CMD[2, i] = th_cmd
            # U: commanded velocity minus the leader velocity the controller used (m/s)
            cc_ = math.cos(th_cmd)
            lc = math.cos(lead[5])
            ux = v_cmd * cc_ * math.cos(psi_cmd) - lead[3] * lc * math.cos(lead[4])
            uy = v_cmd * cc_ * math.sin(psi_cmd) - lead[3] * lc * math.sin(lead[4])
            uz = v_cmd * math.sin(th_cmd) - lead[3] * math.sin(lead[5])
            uu = ux * ux + uy * uy + uz * uz
            vcost = ev[0] * ev[0] + ev[1] * ev[1] + ev[2] * ev[2] + uu
            # metrics on the true error
            w2 = 0.0
            wa = 0.0
            e2 = 0.0
            ea = 0.0
            q2 = 0.0
            qa = 0.0
            viol = False
            bad = False
            rmax = ACC[L.A_MAX_RATIO, i]
            rmax_m = ACC[L.A_MAX_RATIO_MEAS, i]
            for ax in range(3):
                wt = S[ax, i] - LS[ax, r] - P[L.OFF + ax, i]
                q = wt / zv[ax]
                qc = min(max(q, -1.0 + 1e-9), 1.0 - 1e-9)
                et = math.log((1.0 + qc) / (1.0 - qc))
                aq = abs(q)
                w2 += wt * wt
                wa += abs(wt)
                e2 += et * et
                ea += abs(et)
                q2 += q * q
                qa += aq
                rmax = max(rmax, aq)
                rmax_m = max(rmax_m, abs(wv[ax]) / zv[ax])
                if aq >= 1.0:
                    viol = True
                if abs(wt) > mu_inf:
                    bad = True
            ACC[L.A_MAX_RATIO, i] = rmax
            ACC[L.A_MAX_RATIO_MEAS, i] = rmax_m
            ACC[L.A_W2, i] += w2
            ACC[L.A_WABS, i] += wa
            ACC[L.A_E2, i] += e2
            ACC[L.A_EABS, i] += ea
            ACC[L.A_Q2, i] += q2
            ACC[L.A_QABS, i] += qa
            ACC[L.A_N, i] += 1.0
            if k >= steady_from:
                ACC[L.A_STEADY, i] += w2
                ACC[L.A_STEADY + 1, i] += wa
                ACC[L.A_STEADY + 2, i] += e2
                ACC[L.A_STEADY + 3, i] += ea
                ACC[L.A_STEADY + 4, i] += q2
                ACC[L.A_STEADY + 5, i] += qa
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
                for ax in range(3):
                    LOG[j, 9 + ax, i] = S[ax, i] - LS[ax, r] - P[L.OFF + ax, i]
                    LOG[j, 12 + ax, i] = zv[ax]
                    LOG[j, 15 + ax, i] = ev[ax]
                LOG[j, 18, i] = PH[i]
                LOG[j, 19, i] = math.sqrt(na)
                LOG[j, 20, i] = math.sqrt(nc)
                LOG[j, 21, i] = vcost
                LOG[j, 22, i] = math.sqrt(out[0] * out[0] + out[1] * out[1] + out[2] * out[2])
            if k >= n:
                continue
            ACC[L.A_ENERGY, i] += uu * dt
            ACC[L.A_COST, i] += vcost * dt
            # learning laws (21), (23) and adaptive law (28), φ held over the step
            learn_step(phi, s, ca, CC[:, :, i], P[L.K_A, i], P[L.K_C, i], dt)
            b = P[L.GAIN_B, i]
            PH[i] = adaptive_step(PH[i], drive, b, dt, math.exp(-b * dt))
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
            if IP[L.DIST_ON, i] == 1:
                l0, l1, l2 = additive(P, i, t)
                d0x += l0
                d0y += l1
                d0z += l2
                l0, l1, l2 = additive(P, i, t + 0.5 * dt)
                dmx += l0
                dmy += l1
                dmz += l2
                l0, l1, l2 = additive(P, i, t + dt)
                d1x += l0
                d1y += l1
                d1z += l2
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
        for r in prange(R):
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
            if tau > 0.0:
                dec = math.exp(-dt / tau)
                for ax in range(3):
                    sd = RP[L.TURB_SD + ax, r] * math.sqrt(1.0 - dec * dec)
                    GUST[ax, r] = GUST[ax, r] * dec + sd * normal(RIP[L.R_KEY, r], k, 30 + ax)


advance_serial = njit(cache=True, nogil=True)(_advance)
advance_parallel = njit(cache=True, nogil=True, parallel=True)(_advance)


def empty_scratch(nodes: int, n_agents: int) -> np.ndarray:
    """Per-agent scratch rows used inside `advance` (no allocation in the step)."""
    return np.zeros((NSCR_FIXED + nodes, n_agents))
