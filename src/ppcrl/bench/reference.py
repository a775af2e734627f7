"""Accuracy reference: SciPy solve_ivp integrating the same command-held closed loop.

Each control step the commands come from the same interpreted step as the naive loop
(`ppcrl.bench.naive.commands`, learning included); the plant and leader ODEs, eqs.
(1)–(3) through `follower_rhs` and `leader_rhs`, are then integrated over [t_k, t_k + dt]
with the commands held by an adaptive DOP853 at tight tolerances instead of one RK4 step.
"""

import math

import numpy as np
from scipy.integrate import solve_ivp

from ppcrl.bench.naive import commands, leader_targets, setup
from ppcrl.bench.pure import pure
from ppcrl.core import layout as L
from ppcrl.core.plant import follower_rhs, leader_rhs
from ppcrl.core.record import NSTATE
from ppcrl.engine.batch import Batch

follower_rhs_py = pure(follower_rhs)
#: the paper's plant has no rate limits
NO_LIMITS = (math.inf, math.inf, math.inf)
leader_rhs_py = pure(leader_rhs)


def run_reference(
    batch: Batch, steps: int, rtol: float = 1e-12, atol: float = 1e-12
) -> tuple[np.ndarray, int]:
    """Final (M, 6) follower states after `steps` steps and the number of RHS evaluations."""
    f, recs, steady = setup(batch)
    P, _, RP, RIP, SEG, _, _, _, _ = batch.params
    m = len(recs)
    dt = batch.dt
    y = np.concatenate([np.array(batch.state.LS[:, 0]), *(rec[:NSTATE] for rec in recs)])
    eta = [(P[L.ETA, i], P[L.ETA + 1, i], P[L.ETA + 2, i]) for i in range(m)]
    kv, kth = RP[L.LEAD_KV, 0], RP[L.LEAD_KTH, 0]
    nfev = 0
    for k in range(steps):
        t = k * dt
        lead = y[:6]
        vt, rate, tht = leader_targets(SEG, RIP, 0, t)
        cmds = []
        for i, rec in enumerate(recs):
            rec[:NSTATE] = y[6 + 6 * i : 12 + 6 * i]
            cmds.append(commands(rec, lead, t, k, steady, dt, f, rate).copy())

        def rhs(_t, z, cmds=cmds, vt=vt, rate=rate, tht=tht):
            dz = np.empty_like(z)
            dz[:6] = leader_rhs_py(z[3], z[4], z[5], vt, rate, tht, kv, kth)
            for i in range(m):
                o = 6 + 6 * i
                c = cmds[i]
                dz[o : o + 6] = follower_rhs_py(
                    z[o + 3], z[o + 4], z[o + 5], c[0], c[1], c[2], *eta[i], NO_LIMITS
                )
            return dz

        sol = solve_ivp(rhs, (t, t + dt), y, method="DOP853", rtol=rtol, atol=atol)
        nfev += sol.nfev
        y = sol.y[:, -1]
    return y[6:].reshape(m, 6), nfev
