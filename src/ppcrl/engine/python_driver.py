"""A Python-level driver: the same step, metrics, logs and outputs with a plant written in
Python (a flight-dynamics model such as JSBSim, or a test plant).

Per step k it does what the compiled driver (`ppcrl.core.tile`) does, in the same order,
with the compiled loops of `ppcrl.core.sweep` for every phase of the step except the plant:
leader packet → `control` → log → `learn` → the plant's own step → finiteness check and
divergence → leader step. With `FirstOrderPlant` (the compiled first-order model behind
the plant interface) it gives the compiled driver's bits. Fault-free batches only (the
fault pre-step, which needs the leader history, is the compiled driver's); wind is handed
to the plant.
"""

import math
import time
from functools import lru_cache
from typing import Protocol

import numpy as np

from ppcrl.core import layout as L
from ppcrl.core.record import ACC as R_ACC
from ppcrl.core.record import D0, ETA, NSTATE, PH, VC, rows
from ppcrl.core.variants import tiles_for
from ppcrl.engine.batch import Batch, fault_flags
from ppcrl.engine.driver import RawOutput, n_log_samples
from ppcrl.errors import ScenarioError


class Plant(Protocol):
    """What the Python-level driver needs of a plant.

    Its state, as the controller reads it, is (x, y, z, v, ψ, θ) per follower in the frame
    of `ppcrl.core.frame` (m, m/s, rad); its command interface is (v*, ψ*, θ*).
    """

    def step(
        self,
        state: np.ndarray,
        command: np.ndarray,
        eta: np.ndarray,
        wind: np.ndarray,
        dt: float,
        agents: np.ndarray,
    ) -> np.ndarray:
        """The state after dt with the command held: state (6, m), command (3, m), eta (3, m)
        the first-order model's rates (1/s; other plants may ignore them), wind (3, m) in
        m/s, agents (m,) the batch columns of these followers → new state (6, m)."""
        ...


class FirstOrderPlant:
    """The first-order model (1)–(2), compiled, behind the plant interface."""

    def __init__(self, nodes: int = 7) -> None:
        self._step = tiles_for(nodes).sweeps.first_order_all

    def step(
        self,
        state: np.ndarray,
        command: np.ndarray,
        eta: np.ndarray,
        wind: np.ndarray,
        dt: float,
        agents: np.ndarray,
    ) -> np.ndarray:
        out = np.empty_like(state)
        self._step(state, command, eta, wind, dt, out)
        return out


def run_python(batch: Batch, plant: Plant, log_every: int = 0) -> RawOutput:
    """Advance a freshly built batch over its horizon with `plant` (see module)."""
    flags = fault_flags(batch)
    if getattr(plant, "takes_wind", False):  # it makes its own gusts and turbulence
        flags.pop("gusts")
        flags.pop("turbulence")
    on = [name for name, is_on in flags.items() if is_on]
    if on:
        raise ScenarioError(
            "plant",
            f"a Python plant runs batches without faults or neighbour information ({', '.join(on)} "
            "on here)",
        )
    n, dt = batch.steps, batch.dt
    P, IP, RP, RIP, SEG, centres, widths, _, _ = batch.params
    if (RP[L.SAFE_ON] != 0.0).any():
        raise ScenarioError("safety.filter", "runs on the compiled driver only, for now")
    own_limits = getattr(plant, "honours_limits", False)
    if not own_limits and np.isfinite(RP[L.PLANT_ACC : L.PLANT_Q + 1]).any():
        raise ScenarioError(
            "plant",
            "plant.* limits belong to the compiled first-order model; a Python plant "
            "brings its own",
        )
    S, CA, CC, PH_, CMD, _, _, ALIVE, _, LS, GUST, _, _, _, _ = batch.state
    ACC, RACC = batch.acc
    nodes = centres.shape[0]
    literal = bool((IP[L.KIND] == L.LITERAL).any())
    sw = tiles_for(nodes, literal=literal).sweeps
    N = batch.n_agents
    rec = np.zeros(rows(nodes) * N)
    view = rec.reshape(rows(nodes), N)
    n_log = n_log_samples(n, log_every)
    nvars = L.NLOG_FIXED + 2 * nodes
    log = np.full((n_log, nvars, N), np.nan)
    llog = np.full((n_log, 6, batch.n_runs), np.nan)
    run_of = IP[L.RUN]
    all_agents = np.arange(N, dtype=np.int64)
    sw.load_all(
        rec, N, all_agents, N, P, IP, RP, S, CA, CC, PH_, CMD, ACC, GUST, centres, widths, dt
    )
    start = getattr(plant, "start", None)
    if start is not None:  # a plant with its own state (JSBSim) takes the initial one
        start(view[:NSTATE, all_agents], all_agents, dt)
    t0 = time.perf_counter()
    for k in range(n + 1):
        t = k * dt
        live = RACC[L.R_DIV_STEP] < 0
        lost = (ALIVE == 1.0) & (t >= P[L.LOST_AT]) & live[run_of]
        ALIVE[lost] = 0.0
        view[R_ACC + L.A_LOST_T, lost] = t  # the record's accumulators are stored back
        agents = np.flatnonzero((ALIVE == 1.0) & live[run_of]).astype(np.int64)
        m = agents.shape[0]
        if n_log and k % log_every == 0:
            llog[k // log_every][:, live] = LS[:, live]
        if k % batch.separation_every == 0:
            _separation(view, agents, run_of, RACC)
        sw.leaders_to_agents(rec, N, agents, m, IP, RP, LS, SEG, RIP, t)
        sw.control_all(rec, N, agents, m, t, k, k > 0, k >= batch.steady_from, dt)
        if n_log and k % log_every == 0:
            sw.log_all(rec, N, agents, m, log, k // log_every)
            record = getattr(plant, "record", None)
            if record is not None:
                record(k // log_every, n_log, N, agents)
        if k == n:
            break
        sw.learn_all(rec, N, agents, m, dt)
        new = plant.step(
            view[:NSTATE, agents],
            view[VC : VC + 3, agents],
            view[ETA : ETA + 3, agents],
            view[D0 : D0 + 3, agents],
            dt,
            agents,
        )
        view[:NSTATE, agents] = new
        fin = new[0] + new[1] + new[2] + new[3] + new[4] + new[5] + view[PH, agents]
        bad = agents[~np.isfinite(fin)]
        ALIVE[bad] = -1.0
        RACC[L.R_DIV_STEP, run_of[bad]] = k + 1
        sw.leaders_step(LS, SEG, RIP, RP, live, t, dt)
    sw.store_all(rec, N, all_agents, N, S, CA, CC, PH_, CMD, ACC)
    wall = time.perf_counter() - t0
    return RawOutput(
        batch=batch,
        log_every=log_every,
        log=log if n_log else None,
        leader_log=llog if n_log else None,
        wall_time_s=wall,
        plant_log=dict(getattr(plant, "log", {})) if n_log else {},
        plant_events=list(plant.event_list) if hasattr(plant, "event_list") else None,
    )


@lru_cache(maxsize=64)
def _pairs(n: int) -> tuple[np.ndarray, np.ndarray]:
    """The (i, j), i < j, pairs of n agents (read-only)."""
    i, j = np.triu_indices(n, 1)
    i.setflags(write=False)
    j.setflags(write=False)
    return i, j


def _separation(view: np.ndarray, agents: np.ndarray, run_of: np.ndarray, RACC: np.ndarray) -> None:
    """Each run's least distance between two of its flying agents (min of squared
    distances, one square root: the compiled driver's bits)."""
    runs = run_of[agents]
    for r in np.unique(runs):
        own = agents[runs == r]
        if own.shape[0] < 2:
            continue
        x, y, z = view[0, own], view[1, own], view[2, own]
        best2 = math.inf
        if own.shape[0] <= 256:  # every pair at once: the same (dx² + dy²) + dz² per pair
            iu = _pairs(own.shape[0])
            dx = x[iu[0]] - x[iu[1]]
            dy = y[iu[0]] - y[iu[1]]
            dz = z[iu[0]] - z[iu[1]]
            with np.errstate(over="ignore", invalid="ignore"):
                best2 = float((dx * dx + dy * dy + dz * dz).min())
            RACC[L.R_SEP_MIN, r] = min(RACC[L.R_SEP_MIN, r], math.sqrt(best2))
            continue
        for a in range(own.shape[0] - 1):
            dx = x[a] - x[a + 1 :]
            dy = y[a] - y[a + 1 :]
            dz = z[a] - z[a + 1 :]
            with np.errstate(over="ignore", invalid="ignore"):  # a diverging run: inf, nan
                best2 = min(best2, float((dx * dx + dy * dy + dz * dz).min()))
        RACC[L.R_SEP_MIN, r] = min(RACC[L.R_SEP_MIN, r], math.sqrt(best2))
