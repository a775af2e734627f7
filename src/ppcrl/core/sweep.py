"""Compiled loops over every flying agent of a flat record array, for a Python-level driver.

The records of all N agents lie in one flat array, row-major (rows, N): row stride n = N,
agent i's record at p = i, and each loop applies one phase of the step (`ppcrl.core.step`)
to the agents `agents[:m]`. A driver that advances a plant written in Python
(`ppcrl.engine.python_driver`) calls them between its own plant steps. Each compiled
variant (`ppcrl.core.variants`) has its own copies, with its constants.
"""

import math

from ppcrl.core import layout as L
from ppcrl.core.agent import load, store
from ppcrl.core.controller import leader_velocity
from ppcrl.core.jit import jit_internal
from ppcrl.core.libm import sincos
from ppcrl.core.plant import follower_rk4, leader_rk4
from ppcrl.core.record import CH, LEAD, LPRATE, LRATE, LVX, LVY, LVZ, SH
from ppcrl.core.step import control, learn, log_sample

#: the loops a variant copies
FUNCTIONS = (
    "load_all",
    "store_all",
    "leaders_to_agents",
    "control_all",
    "log_all",
    "learn_all",
    "first_order_all",
    "leaders_step",
)


def load_all(rec, n, agents, m, P, IP, RP, S, CA, CC, PH_, CMD, ACC_, GUST, centres, widths, dt):
    """Load agents[:m] into their records."""
    for li in range(m):
        i = agents[li]
        load(rec, i, n, i, P, IP, RP, S, CA, CC, PH_, CMD, ACC_, GUST, centres, widths, dt)


def store_all(rec, n, agents, m, S, CA, CC, PH_, CMD, ACC_):
    """Store agents[:m]'s records back into the batch arrays."""
    for li in range(m):
        store(rec, agents[li], n, agents[li], S, CA, CC, PH_, CMD, ACC_)


@jit_internal
def segment_at(SEG, RIP, r, t):
    """Index of run r's path segment in force at t: the last whose start ≤ t + 1e-9."""
    seg = 0
    for sidx in range(RIP[L.R_NSEG, r]):
        if SEG[sidx, L.SEG_START, r] <= t + 1e-9:
            seg = sidx
    return seg


def leaders_to_agents(rec, n, agents, m, IP, RP, LS, SEG, RIP, t):
    """Each agent's leader packet: its run's leader state, velocity and course cos/sin, and
    the course rate of the path's segment in force at t."""
    for li in range(m):
        i = agents[li]
        r = IP[L.RUN, i]
        seg = segment_at(SEG, RIP, r, t)
        rec[LRATE * n + i] = SEG[seg, L.SEG_RATE, r]
        rec[LPRATE * n + i] = RP[L.LEAD_KTH, r] * (SEG[seg, L.SEG_PITCH, r] - LS[5, r])
        for c in range(6):
            rec[(LEAD + c) * n + i] = LS[c, r]
        lvx, lvy, lvz = leader_velocity(LS[3, r], LS[4, r], LS[5, r])
        sh, ch = sincos(LS[4, r])
        rec[LVX * n + i] = lvx
        rec[LVY * n + i] = lvy
        rec[LVZ * n + i] = lvz
        rec[CH * n + i] = ch
        rec[SH * n + i] = sh


def control_all(rec, n, agents, m, t, k, rate_limited, steady, dt):
    """Phase 2 of the step for agents[:m]."""
    kf = float(k)
    for li in range(m):
        control(rec, agents[li], n, t, kf, rate_limited, steady, dt)


def log_all(rec, n, agents, m, LOG, j):
    """Log sample j of agents[:m]."""
    for li in range(m):
        log_sample(rec, agents[li], n, LOG, j, agents[li])


def learn_all(rec, n, agents, m, dt):
    """Phase 4a of the step (learning) for agents[:m]."""
    for li in range(m):
        learn(rec, agents[li], n, dt)


def first_order_all(state, command, eta, wind, dt, out):
    """The compiled first-order plant (1)–(2) on arrays, as a Python-level driver's plant
    sees them: state (6, m), command (3, m), eta (3, m), wind (3, m) → out (6, m); the
    same RK4 step (`follower_rk4`) as `ppcrl.core.step.plant_step`, without plant limits
    (`ppcrl.engine.python_driver` refuses them)."""
    for i in range(state.shape[1]):
        nx, ny, nz, nv, npsi, nth = follower_rk4(
            state[0, i],
            state[1, i],
            state[2, i],
            state[3, i],
            state[4, i],
            state[5, i],
            command[0, i],
            command[1, i],
            command[2, i],
            eta[0, i],
            eta[1, i],
            eta[2, i],
            dt,
            wind[0, i],
            wind[1, i],
            wind[2, i],
            wind[0, i],
            wind[1, i],
            wind[2, i],
            wind[0, i],
            wind[1, i],
            wind[2, i],
            (math.inf, math.inf, math.inf),
        )
        out[0, i] = nx
        out[1, i] = ny
        out[2, i] = nz
        out[3, i] = nv
        out[4, i] = npsi
        out[5, i] = nth


def leaders_step(LS, SEG, RIP, RP, live, t, dt):
    """One RK4 step of every live run's leader with the segment targets in force at t."""
    for r in range(LS.shape[1]):
        if not live[r]:
            continue
        seg = segment_at(SEG, RIP, r, t)
        nx, ny, nz, nv, npsi, nth = leader_rk4(
            LS[0, r],
            LS[1, r],
            LS[2, r],
            LS[3, r],
            LS[4, r],
            LS[5, r],
            SEG[seg, L.SEG_SPEED, r],
            SEG[seg, L.SEG_RATE, r],
            SEG[seg, L.SEG_PITCH, r],
            RP[L.LEAD_KV, r],
            RP[L.LEAD_KTH, r],
            dt,
        )
        LS[0, r] = nx
        LS[1, r] = ny
        LS[2, r] = nz
        LS[3, r] = nv
        LS[4, r] = npsi
        LS[5, r] = nth
