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
from ppcrl.engine.driver import RawOutput, has_external, n_log_samples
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
    loop = Loop(batch, plant, log_every)
    for k in range(loop.steps + 1):
        agents = loop.begin(k)
        loop.control(k, agents)
        loop.record(k, agents)
        if k == loop.steps:
            break
        loop.learn(agents)
        loop.advance(k, agents)
    return loop.finish()


class Loop:
    """The Python-level driver's step, in phases, on one batch.

    Each phase belongs to one side of the loop: `begin`, `record` and `advance` to the
    plant's (losses, the leader, separation, the plant step, divergence), `control` and
    `learn` to the controller's. `run_python` calls them all on one Loop; the
    hardware-in-the-loop rig (`ppcrl.hil`) builds one Loop in the simulator and one in each
    flight controller from the same scenario and copies between them, exactly, only what
    crosses the link: the state rows and the leader's state one way, the command rows the
    other. So its lockstep runs give this driver's bits.

    Parameters
    ----------
    batch : Batch
        A freshly built batch (fault-free; see module).
    plant : Plant
        The plant the plant's side steps (unused on the controller's side).
    log_every : int
        Log every n-th step (0: no time series).
    """

    def __init__(self, batch: Batch, plant: Plant, log_every: int = 0) -> None:
        flags = fault_flags(batch)
        if getattr(plant, "takes_wind", False):  # it makes its own gusts and turbulence
            flags.pop("gusts")
            flags.pop("turbulence")
        on = [name for name, is_on in flags.items() if is_on]
        if on:
            raise ScenarioError(
                "plant",
                "a Python plant runs batches without faults or neighbour information "
                f"({', '.join(on)} on here)",
            )
        P, IP, RP, _, _, centres, widths, _, _ = batch.params
        if has_external(batch):
            raise ScenarioError(
                "controller.kind",
                "the kind mpc runs on the compiled driver only (not JSBSim, not the HIL rig)",
            )
        if (RP[L.SAFE_ON] != 0.0).any():
            raise ScenarioError("safety.filter", "runs on the compiled driver only, for now")
        own_limits = getattr(plant, "honours_limits", False)
        if not own_limits and np.isfinite(RP[L.PLANT_ACC : L.PLANT_Q + 1]).any():
            raise ScenarioError(
                "plant",
                "plant.* limits belong to the compiled first-order model; a Python plant "
                "brings its own",
            )
        self.batch, self.plant, self.log_every = batch, plant, log_every
        self.steps, self.dt = batch.steps, batch.dt
        S, CA, CC, PH_, CMD, _, _, ALIVE, _, LS, GUST, _, _, _, _ = batch.state
        self.ALIVE, self.LS = ALIVE, LS
        self.ACC, self.RACC = batch.acc
        nodes = centres.shape[0]
        literal = bool((IP[L.KIND] == L.LITERAL).any())
        self.sw = tiles_for(nodes, literal=literal).sweeps
        N = self.N = batch.n_agents
        self.rec = np.zeros(rows(nodes) * N)
        #: the record as (rows, N): rows [0, NSTATE) the state, VC … VC+2 the command
        self.view = self.rec.reshape(rows(nodes), N)
        self.n_log = n_log_samples(self.steps, log_every)
        self.log = np.full((self.n_log, L.NLOG_FIXED + 2 * nodes, N), np.nan)
        self.llog = np.full((self.n_log, 6, batch.n_runs), np.nan)
        self.run_of = IP[L.RUN]
        self.all_agents = np.arange(N, dtype=np.int64)
        self.sw.load_all(
            self.rec, N, self.all_agents, N, P, IP, RP, S, CA, CC, PH_, CMD, self.ACC, GUST,
            centres, widths, self.dt,
        )  # fmt: skip
        start = getattr(plant, "start", None)
        if start is not None:  # a plant with its own state (JSBSim) takes the initial one
            start(self.view[:NSTATE, self.all_agents], self.all_agents, self.dt)
        self.t0 = time.perf_counter()

    def begin(self, k: int) -> np.ndarray:
        """Plant's side, step k: losses, the leader's log, separation; the flying agents
        (batch columns, int64) of the runs still going."""
        t = k * self.dt
        live = self.RACC[L.R_DIV_STEP] < 0
        lost = (self.ALIVE == 1.0) & (t >= self.batch.params.P[L.LOST_AT]) & live[self.run_of]
        self.ALIVE[lost] = 0.0
        self.view[R_ACC + L.A_LOST_T, lost] = t  # the record's accumulators are stored back
        agents = np.flatnonzero((self.ALIVE == 1.0) & live[self.run_of]).astype(np.int64)
        if self.n_log and k % self.log_every == 0:
            self.llog[k // self.log_every][:, live] = self.LS[:, live]
        if k % self.batch.separation_every == 0:
            _separation(self.view, agents, self.run_of, self.RACC)
        return agents

    def control(self, k: int, agents: np.ndarray) -> None:
        """Controller's side, step k: the leader's packet, the law (the command into rows
        VC …), the metrics and, at a logged step, the log."""
        b, m = self.batch, agents.shape[0]
        IP, RP, RIP, SEG = b.params.IP, b.params.RP, b.params.RIP, b.params.SEG
        t = k * self.dt
        self.sw.leaders_to_agents(self.rec, self.N, agents, m, IP, RP, self.LS, SEG, RIP, t)
        self.sw.control_all(self.rec, self.N, agents, m, t, k, k > 0, k >= b.steady_from, self.dt)
        self.log_sample(k, agents)

    def log_sample(self, k: int, agents: np.ndarray) -> None:
        """At a logged step, the record's log rows of these agents."""
        if self.n_log and k % self.log_every == 0:
            self.sw.log_all(
                self.rec, self.N, agents, agents.shape[0], self.log, k // self.log_every
            )

    def record(self, k: int, agents: np.ndarray) -> None:
        """Plant's side, step k: at a logged step, what the plant itself logs."""
        record = getattr(self.plant, "record", None)
        if record is not None and self.n_log and k % self.log_every == 0:
            record(k // self.log_every, self.n_log, self.N, agents)

    def learn(self, agents: np.ndarray) -> None:
        """Controller's side: the learning laws over dt."""
        self.sw.learn_all(self.rec, self.N, agents, agents.shape[0], self.dt)

    def advance(self, k: int, agents: np.ndarray) -> None:
        """Plant's side, step k → k + 1: the plant with the command of rows VC …, the
        finiteness check (a non-finite agent's run diverges at k + 1), the leader."""
        view = self.view
        new = self.plant.step(
            view[:NSTATE, agents],
            view[VC : VC + 3, agents],
            view[ETA : ETA + 3, agents],
            view[D0 : D0 + 3, agents],
            self.dt,
            agents,
        )
        view[:NSTATE, agents] = new
        fin = new[0] + new[1] + new[2] + new[3] + new[4] + new[5] + view[PH, agents]
        bad = agents[~np.isfinite(fin)]
        live = self.RACC[L.R_DIV_STEP] < 0  # the leader still steps in the step it diverged
        self.ALIVE[bad] = -1.0
        self.RACC[L.R_DIV_STEP, self.run_of[bad]] = k + 1
        p = self.batch.params
        self.sw.leaders_step(self.LS, p.SEG, p.RIP, p.RP, live, k * self.dt, self.dt)

    def finish(self) -> RawOutput:
        """Store the records back into the batch; what the run produced."""
        b = self.batch
        S, CA, CC, PH_, CMD = b.state[:5]
        self.sw.store_all(self.rec, self.N, self.all_agents, self.N, S, CA, CC, PH_, CMD, self.ACC)
        plant = self.plant
        return RawOutput(
            batch=b,
            log_every=self.log_every,
            log=self.log if self.n_log else None,
            leader_log=self.llog if self.n_log else None,
            wall_time_s=time.perf_counter() - self.t0,
            plant_log=dict(getattr(plant, "log", {})) if self.n_log else {},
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
