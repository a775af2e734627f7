"""Pack resolved runs into the structure-of-arrays batch the kernel advances.

All runs of a batch share dt, horizon and RBF size (`structure_key`); they may differ in
every other number, follower count included. Agents of run r occupy columns
[RIP[R_FIRST, r], RIP[R_FIRST, r] + RIP[R_COUNT, r]).
"""

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ppcrl.core import layout as L
from ppcrl.core.arrays import Acc, Params, State
from ppcrl.core.kinds import EXTERNAL
from ppcrl.engine import limits, navigation
from ppcrl.engine.padding import padded, padded_empty, padded_full
from ppcrl.engine.setup import Resolved
from ppcrl.errors import ScenarioError


@dataclass
class Batch:
    """Parameters and initial state of a batch (arrays are owned by the batch); the engine
    numbers its runs share (`structure_key`)."""

    runs: list[Resolved]
    dt: float
    steps: int
    steady_from: int
    separation_every: int
    params: Params
    state: State
    acc: Acc

    @property
    def n_agents(self) -> int:
        return int(self.state[0].shape[1])

    @property
    def n_runs(self) -> int:
        return len(self.runs)


def fault_signature(r: Resolved) -> tuple[bool, ...]:
    """Which fault models the run has on: noise, bias, drift, sensor delay, fixes slower
    than the step, the navigation filter, link delay,
    extrapolation, packet loss, l(t), gusts, turbulence, neighbour information — what sets
    the flags and rows
    `has_faults` reads (`_fill_agent_params`, `_run_params`; tests/test_tiles.py checks
    that the two agree)."""
    sc = r.scenario
    sen, link, wind = sc.sensors, sc.link, sc.wind
    return (
        sen.noise_sigma_m > 0,
        any(sen.bias_m),
        sen.drift_sigma_m > 0,
        sen.delay_s > 0,
        navigation.gnss_every(sc) > 1,
        sc.navigation.estimator == "kalman",
        round(link.delay_s / r.dt) > 0,
        link.extrapolate,
        link.loss_probability > 0,
        bool(np.any(r.dist != 0.0)),
        any(a != 0.0 for a in wind.gust_amplitude),
        bool(any(wind.turbulence_sigma) and wind.turbulence_tau_s > 0),
        r.neighbours,
    )


def run_has_faults(r: Resolved) -> bool:
    """Whether the run has a sensor, link, disturbance or gust fault (`fault_signature`)."""
    return any(fault_signature(r))


def fault_flags(batch: "Batch") -> dict[str, bool]:
    """Which fault models are on in the batch's arrays, by name (`has_faults`)."""
    P, IP, RP = batch.params.P, batch.params.IP, batch.params.RP
    return {
        "sensors": bool(IP[L.MEAS_ON].any()),
        "link delay": bool(IP[L.LEAD_DELAY].any()),
        "disturbance": bool(IP[L.DIST_ON].any()),
        "extrapolation": bool(IP[L.EXTRAP].any()),
        "packet loss": bool((P[L.LOSS_P] > 0.0).any()),
        "gusts": bool((RP[L.GUST_A : L.GUST_A + 3] != 0.0).any()),
        "turbulence": bool((RP[L.TURB_TAU] > 0.0).any()),
        "neighbours": bool(IP[L.NBR].any()),
    }


def has_faults(batch: "Batch") -> bool:
    """Whether any sensor, link, disturbance or gust fault, or neighbour information, is on
    in the batch's arrays (the kernel variant with the fault pre-step is then needed: its
    packet is what the controller sees in place of the leader's true state)."""
    return any(fault_flags(batch).values())


def structure_key(r: Resolved) -> tuple:
    """Runs with equal keys can share a batch (one kernel call advances them together).
    Runs with and without faults go to separate batches: the fault-free ones then run on
    the variant without the fault pre-step."""
    return (
        run_has_faults(r),
        r.dt,
        r.steps,
        r.steady_from,
        r.separation_every,
        r.centres.tobytes(),
        r.widths.tobytes(),
        r.kind == "literal",
        r.kind in EXTERNAL,
        r.scenario.controller.mpc if r.kind in EXTERNAL else None,
        _plant_key(r),
    )


def _plant_key(r: Resolved) -> tuple:
    """What a batch's runs share about their plant: the kind, and for JSBSim the aircraft
    and the origin its geodesy starts from (`JSBSimPlant.for_batch` takes one of each)."""
    pl = r.scenario.plant
    if pl.kind == "first-order":
        return (pl.kind,)
    o = r.scenario.origin
    return (pl.kind, pl.aircraft, pl.aircraft_root, o.latitude_deg, o.longitude_deg)


def _fill_agent_params(P: np.ndarray, IP: np.ndarray, r: Resolved, run: int) -> None:
    """Fill the (zeroed) columns P (NP, m), IP (NI, m) of run `run`'s m followers."""
    sc = r.scenario
    ctl, env, act, sen, link = sc.controller, sc.envelope, sc.actuators, sc.sensors, sc.link
    eta = np.array(sc.autopilot.eta, dtype=float)
    P[L.OFF : L.OFF + 3] = r.offsets.T
    P[L.FRAME] = (2.0 if r.frame_pitch else 1.0) if r.frame_leader else 0.0
    P[L.MU0 : L.MU0 + 3] = r.mu0.T
    P[L.MU_INF] = sc.funnel.mu_inf
    P[L.RHO] = r.rho
    P[L.ETA : L.ETA + 3] = (eta[None, :] + r.delta_eta).T
    P[L.ETA_NOM : L.ETA_NOM + 3] = eta[:, None]
    P[L.GAIN_C], P[L.GAIN_A], P[L.GAIN_B] = ctl.c, ctl.a, ctl.b
    P[L.K_C], P[L.K_A], P[L.K_V] = ctl.k_c, ctl.k_a, ctl.k_v
    P[L.V_MIN], P[L.V_MAX] = env.speed_min, env.speed_max
    P[L.PITCH_MAX] = math.radians(env.pitch_max_deg)
    P[L.ALONG_MIN], P[L.ALONG_MAX] = env.along_min, env.along_max
    P[L.CROSS], P[L.VERT] = env.cross, env.vertical
    P[L.CMD_V_MIN], P[L.CMD_V_MAX] = act.speed_min, act.speed_max
    P[L.CMD_PITCH_MAX] = math.radians(act.pitch_max_deg)
    P[L.RATE_V] = act.speed_rate
    P[L.RATE_PSI] = math.radians(act.course_rate_deg_s)
    P[L.RATE_TH] = math.radians(act.pitch_rate_deg_s)
    P[L.NOISE_SD] = sen.noise_sigma_m
    P[L.BIAS : L.BIAS + 3] = np.array(sen.bias_m)[:, None]
    P[L.DRIFT_SD], P[L.DRIFT_TAU] = sen.drift_sigma_m, sen.drift_tau_s
    P[L.NAV_QW] = sc.navigation.wind_walk**2
    P[L.LOSS_P] = link.loss_probability
    P[L.LOST_AT] = r.lost_at
    P[L.DIST : L.DIST + 30] = r.dist.T
    dt = sc.sim.dt
    IP[L.RUN] = run
    IP[L.KIND] = L.KINDS[r.kind]
    IP[L.KEY] = r.keys
    IP[L.MEAS_DELAY] = round(sen.delay_s / dt)
    IP[L.LEAD_DELAY] = round(link.delay_s / dt)
    IP[L.DIST_ON] = int(np.any(r.dist != 0.0))
    kalman = sc.navigation.estimator == "kalman"
    every = navigation.gnss_every(sc)
    meas = sen.noise_sigma_m > 0 or any(sen.bias_m) or sen.drift_sigma_m > 0 or sen.delay_s > 0
    IP[L.MEAS_ON] = int(meas or kalman or every > 1)
    IP[L.NAV_KF] = int(kalman)
    IP[L.NAV_WARM] = int(kalman and sc.navigation.start == "converged")
    IP[L.GNSS_EVERY] = every
    IP[L.EXTRAP] = int(link.extrapolate)
    IP[L.NBR] = int(r.neighbours)
    IP[L.NBR_OWN] = int(r.neighbours and sc.communication.velocity == "own")


def _fill_edges(
    EDGE: np.ndarray, EDGEI: np.ndarray, IP: np.ndarray, r: Resolved, c0: int, e0: int
) -> int:
    """Run r's edges into columns e0 … of the edge arrays (sources as batch columns, its
    agents at c0 …) and each agent's in-edge range into IP (NI, m); returns the next free
    column."""
    pairs, win = r.edges, r.edge_windows
    ne = pairs.shape[0]
    EDGE[L.E_ON, e0 : e0 + ne] = win[:, 0]
    EDGE[L.E_OFF, e0 : e0 + ne] = win[:, 1]
    EDGEI[L.E_SRC, e0 : e0 + ne] = np.where(pairs[:, 0] < 0, -1, pairs[:, 0] + c0)
    EDGEI[L.E_DST, e0 : e0 + ne] = pairs[:, 1] + c0
    counts = np.bincount(pairs[:, 1], minlength=r.count) if ne else np.zeros(r.count, int)
    IP[L.EDGE_COUNT] = counts
    IP[L.EDGE_FIRST] = e0 + np.concatenate([[0], np.cumsum(counts)[:-1]])
    return e0 + ne


Segments = list[tuple[float, float, float, float]]


def _run_params(r: Resolved) -> tuple[np.ndarray, np.ndarray, Segments]:
    sc = r.scenario
    ld, wind = sc.leader, sc.wind
    rp = np.zeros(L.NRP)
    rp[L.LEAD0 : L.LEAD0 + 6] = [
        *ld.position,
        ld.speed,
        math.radians(ld.course_deg),
        math.radians(ld.pitch_deg),
    ]
    rp[L.LEAD_KV], rp[L.LEAD_KTH] = ld.speed_rate, ld.pitch_rate
    rp[L.WIND : L.WIND + 3] = wind.constant
    rp[L.GUST_A : L.GUST_A + 3] = wind.gust_amplitude
    rp[L.GUST_F] = wind.gust_frequency_hz
    rp[L.TURB_SD : L.TURB_SD + 3] = wind.turbulence_sigma
    rp[L.TURB_TAU] = wind.turbulence_tau_s if any(wind.turbulence_sigma) else 0.0
    limits.fill(rp, sc)
    saf = sc.safety
    rp[L.SAFE_ON] = 1.0 if saf.filter else 0.0
    rp[L.SAFE_D] = saf.min_separation_m + saf.filter_margin_m
    rp[L.SAFE_G] = saf.filter_gain
    segs = list(r.segments)
    rip = np.zeros(L.NRI, dtype=np.int64)
    rip[L.R_KEY], rip[L.R_NSEG], rip[L.R_COUNT] = r.run_key, len(segs), r.count
    return rp, rip, segs


def build_batch(runs: Sequence[Resolved]) -> Batch:
    """Arrays for the kernel from resolved runs that share `structure_key`."""
    runs = list(runs)
    if not runs:
        raise ScenarioError("batch", "needs at least one run")
    keys = {structure_key(r) for r in runs}
    if len(keys) != 1:
        raise ScenarioError(
            "batch",
            "runs differ in faults, dt, duration, steady_fraction, separation_every, RBF "
            "layout or literal/other controller kind",
        )
    first = runs[0]
    dt, steps = first.dt, first.steps
    # the batch arrays are allocated whole, in the padded buffers the kernels want
    # (`ppcrl.engine.padding`), and filled run by run (no per-run copies to concatenate:
    # the build's peak memory stays close to the arrays it returns)
    n = sum(r.count for r in runs)
    nodes = first.actor0.shape[1]
    P = padded_full((L.NP, n), 0.0)
    IP = padded_full((L.NI, n), 0, np.int64)
    S = padded_empty((6, n))
    CA = padded_empty((nodes, 3, n))
    CC = padded_empty((nodes, 3, n))
    PH = np.empty(n)
    ne = sum(r.edges.shape[0] for r in runs)
    EDGE = padded_full((L.NEDGE, max(ne, 1)), 0.0)
    EDGEI = padded_full((L.NEDGEI, max(ne, 1)), -1, np.int64)
    # the navigation state only where `measure` runs (batches with faults; one dummy
    # column otherwise, so a fault-free agent carries none of it)
    faulty = run_has_faults(first)
    NAV = padded_full((L.NNAV, n if faulty else 1), 0.0)
    rps, rips, segs_all = [], [], []
    col = 0
    e0 = 0
    for j, r in enumerate(runs):
        c0, c1 = col, col + r.count
        _fill_agent_params(P[:, c0:c1], IP[:, c0:c1], r, j)
        e0 = _fill_edges(EDGE, EDGEI, IP[:, c0:c1], r, c0, e0)
        S[:, c0:c1] = r.init.T
        if faulty:
            cov0 = np.array(navigation.covariance0(r.scenario))
            NAV[L.NAV_COV : L.NAV_COV + 6, c0:c1] = cov0[:, None]
            if r.nav_error0.shape[0] == r.count:  # the converged start's errors
                e = r.nav_error0
                NAV[L.NAV_POS : L.NAV_POS + 3, c0:c1] = e[:, :, 0].T
                NAV[L.NAV_WIND : L.NAV_WIND + 3, c0:c1] = e[:, :, 1].T
                NAV[L.NAV_BIAS : L.NAV_BIAS + 3, c0:c1] = e[:, :, 2].T
        CA[:, :, c0:c1] = r.actor0.T[:, None, :]
        CC[:, :, c0:c1] = r.critic0.T[:, None, :]
        PH[c0:c1] = r.scenario.controller.psi_hat0
        rp, rip, segs = _run_params(r)
        rip[L.R_FIRST] = col
        col = c1
        rps.append(rp)
        rips.append(rip)
        segs_all.append(segs)
    RP = padded(np.stack(rps, axis=1))
    RIP = padded(np.stack(rips, axis=1))
    nseg = max(len(s) for s in segs_all)
    SEG = padded_full((nseg, 4, len(runs)), 0.0)
    for j, segs in enumerate(segs_all):
        SEG[: len(segs), :, j] = np.array(segs)
    CMD = padded(S[3:6])
    PKT = padded_full((7, n), 0.0)
    # with neighbours, a follower's first estimate of the leader's velocity is its own
    PKT[3:6] = np.where(IP[L.NBR] == 1, S[3:6], 0.0)
    ALIVE = np.ones(n)
    dm = int(IP[L.MEAS_DELAY].max()) + 1
    MH = padded_full((dm, 3, n) if dm > 1 else (1, 3, 1), 0.0)
    LS = padded(RP[L.LEAD0 : L.LEAD0 + 6])
    GUST = padded_full((3, len(runs)), 0.0)
    dl = int(IP[L.LEAD_DELAY].max()) + 1
    LH = padded_full((dl, 6, len(runs)), 0.0)
    RW = padded_full((9, len(runs)), 0.0)
    ACC = padded_full((L.NACC, n), 0.0)
    ACC[L.A_LAST_BAD] = -1.0
    ACC[L.A_LOST_T] = math.inf
    RACC = padded_full((L.NRACC, len(runs)), 0.0)
    RACC[L.R_SEP_MIN] = math.inf
    RACC[L.R_DIV_STEP] = -1.0
    centres = np.array(first.centres, order="C")  # copies: owned by the batch
    if any(r.kind == "literal" for r in runs):
        centres6 = np.ascontiguousarray(np.hstack([centres, centres]))
    else:
        centres6 = centres
    EPKT = padded_full((7, max(ne, 1)), -1.0)
    dh = int(IP[L.LEAD_DELAY, IP[L.NBR] == 1].max(initial=0)) + 1
    AH = padded_full((dh, 6, n) if ne else (1, 6, 1), 0.0)
    params = Params(P, IP, RP, RIP, SEG, centres6, np.array(first.widths, order="C"), EDGE, EDGEI)
    state = State(S, CA, CC, PH, CMD, NAV, PKT, ALIVE, MH, LS, GUST, LH, RW, EPKT, AH)
    return Batch(
        runs=runs,
        dt=dt,
        steps=steps,
        steady_from=first.steady_from,
        separation_every=first.separation_every,
        params=params,
        state=state,
        acc=Acc(ACC, RACC),
    )
