"""Baseline: the closed loop as a plain per-UAV Python loop (the way a port of MATLAB
scripts looks), calling the interpreted step (`ppcrl.core.step`, through
`ppcrl.bench.pure`) one UAV and one step at a time, on a one-agent record.

Only what the benchmark scenario needs is supported: no sensor, link or wind faults.
"""

import types

import numpy as np

from ppcrl.bench.pure import pure
from ppcrl.core import layout as L
from ppcrl.core import step
from ppcrl.core.agent import load
from ppcrl.core.controller import leader_velocity
from ppcrl.core.libm import sincos
from ppcrl.core.plant import leader_rk4
from ppcrl.core.record import CH, D0, LEAD, LRATE, LVX, NSTATE, SH, VC, rows
from ppcrl.engine.batch import Batch


def interpreted(
    exact: bool = False, nodes: int = 7, literal: bool = False
) -> types.SimpleNamespace:
    """The interpreted functions the baselines call (see `ppcrl.bench.pure.pure`), with the
    step's compile-time constants for `nodes` RBF nodes and the literal law on or off."""
    c = {"NN": nodes, "LAW": step._literal_law if literal else step._position_law}
    return types.SimpleNamespace(
        load=pure(load, exact),
        control=pure(step.control, exact, c),
        learn=pure(step.learn, exact, c),
        plant=pure(step.plant_step, exact, c),
        leader=pure(leader_rk4, exact),
        velocity=pure(leader_velocity, exact),
        sincos=pure(sincos, exact),
    )


def check_supported(batch: Batch) -> None:
    P, IP, RP = batch.params.P, batch.params.IP, batch.params.RP
    if (
        IP[L.MEAS_ON].any()
        or IP[L.LEAD_DELAY].any()
        or IP[L.DIST_ON].any()
        or P[L.LOSS_P].any()
        or RP[L.WIND : L.WIND + 3].any()
        or RP[L.GUST_A : L.GUST_A + 3].any()
        or RP[L.TURB_TAU].any()
        or np.isfinite(P[L.LOST_AT]).any()
        or IP[L.NBR].any()
    ):
        raise ValueError("the baselines support fault-free scenarios only")


def records(batch: Batch, f: types.SimpleNamespace) -> list[np.ndarray]:
    """One record per follower of the (single-run) batch, loaded as the engine loads it."""
    P, IP, RP, _, _, centres, widths, _, _ = batch.params
    st = batch.state
    S0, CA0, CC0, PH0 = (np.array(a) for a in (st.S, st.CA, st.CC, st.PH))
    m = S0.shape[1]
    acc = np.zeros((L.NACC, m))
    gust = np.zeros((3, 1))
    out = []
    for i in range(m):
        rec = np.zeros(rows(CA0.shape[0]))
        f.load(
            rec,
            0,
            1,
            i,
            P,
            IP,
            RP,
            S0,
            CA0,
            CC0,
            PH0,
            S0[3:6],
            acc,
            gust,
            centres,
            widths,
            batch.dt,
        )
        out.append(rec)
    return out


def set_leader(
    rec: np.ndarray, lead: np.ndarray, f: types.SimpleNamespace, rate: float = 0.0
) -> None:
    """The leader packet the step reads: its state, velocity, course cos/sin and the
    course rate of its path."""
    rec[LEAD : LEAD + 6] = lead
    rec[LRATE] = rate
    rec[LVX : LVX + 3] = f.velocity(lead[3], lead[4], lead[5])
    rec[SH], rec[CH] = f.sincos(lead[4])


def commands(
    rec: np.ndarray,
    lead: np.ndarray,
    t: float,
    k: int,
    steady_from: int,
    dt: float,
    f: types.SimpleNamespace,
    rate: float = 0.0,
) -> np.ndarray:
    """Phases 2 and 4a of the step for one follower (its commands, then its learning);
    returns the commands (v*, ψ*, θ*)."""
    set_leader(rec, lead, f, rate)
    f.control(rec, 0, 1, t, float(k), k > 0, k >= steady_from, dt)
    f.learn(rec, 0, 1, dt)
    return rec[VC : VC + 3]


def leader_targets(SEG, RIP, r, t):
    seg = 0
    for sidx in range(int(RIP[L.R_NSEG, r])):
        if SEG[sidx, L.SEG_START, r] <= t + 1e-9:
            seg = sidx
    return SEG[seg, L.SEG_SPEED, r], SEG[seg, L.SEG_RATE, r], SEG[seg, L.SEG_PITCH, r]


def setup(batch: Batch, exact: bool = False) -> tuple[types.SimpleNamespace, list, int]:
    """(interpreted functions, records, first steady step) for a supported batch."""
    check_supported(batch)
    literal = bool((batch.params.IP[L.KIND] == L.LITERAL).any())
    f = interpreted(exact, batch.params.centres.shape[0], literal)
    return f, records(batch, f), batch.steady_from


def run_naive(batch: Batch, steps: int, exact: bool = False) -> np.ndarray:
    """Advance the (single-run, fault-free) batch `steps` steps; returns (M, 6) final states.

    Works on copies: the batch is left as it was. exact: interpret `ppcrl.core.libm` too
    (the engine's bits) instead of calling Python's `math`.
    """
    f, recs, steady = setup(batch, exact)
    _, _, RP, RIP, SEG, _, _, _, _ = batch.params
    dt = batch.dt
    lead = np.array(batch.state.LS[:, 0])
    trajectory = []  # what a script would keep for its plots
    for k in range(steps):
        t = k * dt
        vt, rate, tht = leader_targets(SEG, RIP, 0, t)
        for rec in recs:
            commands(rec, lead, t, k, steady, dt, f, rate)
            f.plant(rec, 0, 1, dt, D0, D0, D0)
            trajectory.append(rec[:3].copy())
        lead = np.array(f.leader(*lead, vt, rate, tht, RP[L.LEAD_KV, 0], RP[L.LEAD_KTH, 0], dt))
    return np.array([rec[:NSTATE] for rec in recs])
