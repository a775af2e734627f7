"""Accuracy reference: SciPy solve_ivp integrating the same command-held closed loop.

Each control step the commands come from the same (interpreted) control law as the naive
loop; the plant and leader ODEs, eqs. (1)–(3) through `follower_rhs` and `leader_rhs`,
are then integrated over [t_k, t_k + dt] with the commands held by an adaptive DOP853
at tight tolerances instead of one RK4 step. The learning laws use the same exact
zero-order-hold solution as the engine.
"""

import math

import numpy as np
from scipy.integrate import solve_ivp

from ppcrl.bench.naive import PY, check_supported, commands, leader_targets
from ppcrl.bench.pure import pure
from ppcrl.core import layout as L
from ppcrl.core.plant import follower_rhs, leader_rhs
from ppcrl.engine.batch import Batch

follower_rhs_py = pure(follower_rhs)
leader_rhs_py = pure(leader_rhs)


def run_reference(
    batch: Batch, steps: int, rtol: float = 1e-12, atol: float = 1e-12
) -> tuple[np.ndarray, int]:
    """Final (M, 6) follower states after `steps` steps and the number of RHS evaluations."""
    check_supported(batch)
    P, IP, RP, RIP, SEG, centres, widths = batch.params
    S0, CA0, CC0, PH0 = batch.state[0], batch.state[1], batch.state[2], batch.state[3]
    m = S0.shape[1]
    dt = batch.dt
    y = np.concatenate([np.array(batch.state[9][:, 0]), np.array(S0.T).ravel()])
    actors = [np.array(CA0[:, :, i]) for i in range(m)]
    critics = [np.array(CC0[:, :, i]) for i in range(m)]
    psi_hat = [float(PH0[i]) for i in range(m)]
    prev = [tuple(S0[3:6, i]) for i in range(m)]
    eta = [(P[L.ETA, i], P[L.ETA + 1, i], P[L.ETA + 2, i]) for i in range(m)]
    kv, kth = RP[L.LEAD_KV, 0], RP[L.LEAD_KTH, 0]
    nfev = 0
    for k in range(steps):
        t = k * dt
        lead = y[:6]
        cmds = []
        for i in range(m):
            x = y[6 + 6 * i : 12 + 6 * i]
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
            )
            prev[i] = cmd
            cmds.append(cmd)
            PY.learn(phi, s, actors[i], critics[i], P[L.K_A, i], P[L.K_C, i], dt)
            b = P[L.GAIN_B, i]
            psi_hat[i] = PY.adaptive(psi_hat[i], drive, b, dt, math.exp(-b * dt))
        vt, rate, tht = leader_targets(SEG, RIP, 0, t)

        def rhs(_t, z, cmds=cmds, vt=vt, rate=rate, tht=tht):
            dz = np.empty_like(z)
            dz[:6] = leader_rhs_py(z[3], z[4], z[5], vt, rate, tht, kv, kth)
            for i in range(m):
                o = 6 + 6 * i
                c = cmds[i]
                dz[o : o + 6] = follower_rhs_py(
                    z[o + 3], z[o + 4], z[o + 5], c[0], c[1], c[2], *eta[i]
                )
            return dz

        sol = solve_ivp(rhs, (t, t + dt), y, method="DOP853", rtol=rtol, atol=atol)
        nfev += sol.nfev
        y = sol.y[:, -1]
    return y[6:].reshape(m, 6), nfev
