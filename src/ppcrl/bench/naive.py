"""Baseline: the closed loop as a plain per-UAV Python loop (the way a port of MATLAB
scripts looks), calling the interpreted core functions one UAV and one step at a time.

Only what the benchmark scenario needs is supported: no sensor, link or wind faults.
"""

import types

import numpy as np

from ppcrl.bench.pure import pure
from ppcrl.core import layout as L
from ppcrl.core.actor_critic import adaptive_step, learn_step
from ppcrl.core.controller import actuator_limits, control
from ppcrl.core.funnel import funnel
from ppcrl.core.libm import exp
from ppcrl.core.plant import follower_rk4, leader_rk4
from ppcrl.engine.batch import Batch


def interpreted(exact: bool = False) -> types.SimpleNamespace:
    """The interpreted core functions the baselines call (see `ppcrl.bench.pure.pure`)."""
    return types.SimpleNamespace(
        control=pure(control, exact),
        actuator=pure(actuator_limits, exact),
        learn=pure(learn_step, exact),
        adaptive=pure(adaptive_step, exact),
        follower=pure(follower_rk4, exact),
        leader=pure(leader_rk4, exact),
        funnel=pure(funnel, exact),
        exp=pure(exp, exact),
    )


PY = interpreted()


def check_supported(batch: Batch) -> None:
    P, IP, RP = batch.params[0], batch.params[1], batch.params[2]
    if (
        IP[L.MEAS_ON].any()
        or IP[L.LEAD_DELAY].any()
        or IP[L.DIST_ON].any()
        or P[L.LOSS_P].any()
        or RP[L.WIND : L.WIND + 3].any()
        or RP[L.GUST_A : L.GUST_A + 3].any()
        or RP[L.TURB_TAU].any()
        or np.isfinite(P[L.LOST_AT]).any()
    ):
        raise ValueError("the baselines support fault-free scenarios only")


def commands(P, i, kind, x, lead, t, psi_hat, ca, centres, widths, prev, k, dt, f=PY):
    """Commands of follower i at step k: funnel, control law, actuator limits (interpreted)."""
    w = np.array(
        [
            x[0] - lead[0] - P[L.OFF, i],
            x[1] - lead[1] - P[L.OFF + 1, i],
            x[2] - lead[2] - P[L.OFF + 2, i],
        ]
    )
    zeta = np.empty(3)
    zd = np.empty(3)
    for ax in range(3):
        zeta[ax], zd[ax] = f.funnel(t, P[L.MU0 + ax, i], P[L.MU_INF, i], P[L.RHO, i])
    e = np.empty(6)
    phi = np.empty(centres.shape[0])
    out = np.empty(3)
    v_cmd, psi_cmd, th_cmd, s, drive = f.control(
        kind, w, zeta, zd, lead, x[3], x[4], x[5], psi_hat, ca, centres, widths, P, i, e, phi, out
    )
    v_cmd, psi_cmd, th_cmd = f.actuator(
        v_cmd, psi_cmd, th_cmd, prev[0], prev[1], prev[2], k > 0, P, i, dt
    )
    return (v_cmd, psi_cmd, th_cmd), phi, s, drive


def leader_targets(SEG, RIP, r, t):
    seg = 0
    for sidx in range(int(RIP[L.R_NSEG, r])):
        if SEG[sidx, L.SEG_START, r] <= t + 1e-9:
            seg = sidx
    return SEG[seg, L.SEG_SPEED, r], SEG[seg, L.SEG_RATE, r], SEG[seg, L.SEG_PITCH, r]


def run_naive(batch: Batch, steps: int, exact: bool = False) -> np.ndarray:
    """Advance the (single-run, fault-free) batch `steps` steps; returns (M, 6) final states.

    Works on copies: the batch is left as it was. exact: interpret `ppcrl.core.libm` too
    (the engine's bits) instead of calling Python's `math`.
    """
    f = interpreted(exact) if exact else PY
    check_supported(batch)
    P, IP, RP, RIP, SEG, centres, widths = batch.params
    S0, CA0, CC0, PH0 = batch.state[0], batch.state[1], batch.state[2], batch.state[3]
    m = S0.shape[1]
    dt = batch.dt
    uavs = [np.array(S0[:, i]) for i in range(m)]
    actors = [np.array(CA0[:, :, i]) for i in range(m)]
    critics = [np.array(CC0[:, :, i]) for i in range(m)]
    psi_hat = [float(PH0[i]) for i in range(m)]
    prev = [tuple(S0[3:6, i]) for i in range(m)]
    lead = np.array(batch.state[9][:, 0])
    trajectory = []  # what a script would keep for its plots
    for k in range(steps):
        t = k * dt
        for i in range(m):
            x = uavs[i]
            cmd, phi, s, drive = commands(
                P,
                i,
                int(IP[L.KIND, i]),
                x,
                lead,
                t,
                psi_hat[i],
                actors[i],
                centres,
                widths,
                prev[i],
                k,
                dt,
                f,
            )
            prev[i] = cmd
            f.learn(phi, s, actors[i], critics[i], P[L.K_A, i], P[L.K_C, i], dt)
            b = P[L.GAIN_B, i]
            psi_hat[i] = f.adaptive(psi_hat[i], drive, b, dt, f.exp(-b * dt))
            uavs[i] = np.array(
                f.follower(
                    x[0],
                    x[1],
                    x[2],
                    x[3],
                    x[4],
                    x[5],
                    cmd[0],
                    cmd[1],
                    cmd[2],
                    P[L.ETA, i],
                    P[L.ETA + 1, i],
                    P[L.ETA + 2, i],
                    dt,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                )
            )
            trajectory.append(uavs[i][:3])
        vt, rate, tht = leader_targets(SEG, RIP, 0, t)
        lead = np.array(
            f.leader(
                lead[0],
                lead[1],
                lead[2],
                lead[3],
                lead[4],
                lead[5],
                vt,
                rate,
                tht,
                RP[L.LEAD_KV, 0],
                RP[L.LEAD_KTH, 0],
                dt,
            )
        )
    return np.array(uavs)
