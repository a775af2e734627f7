"""Drive the kernel over the horizon: chunking, logging buffers, threads.

Memory with logging off is O(agents): the per-agent state, parameters and streaming
accumulators (a few hundred doubles). Minimum separation is exact for every formation
size, inside the kernel, every `separation_every` steps (`ppcrl.core.tile._near_min2`).
"""

import itertools
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from ppcrl.core import layout as L
from ppcrl.core.arrays import Acc, Params, State
from ppcrl.core.kinds import EXTERNAL, KINDS
from ppcrl.core.tile import SMALL_T as TILE_LANES_SMALL
from ppcrl.core.tile import T as TILE_LANES
from ppcrl.core.variants import available_cores, tiles_for
from ppcrl.engine.batch import Batch, has_faults
from ppcrl.engine.padding import is_padded, padded

PARALLEL_MIN_AGENTS = 64


class ChunkController(Protocol):
    """A controller written in Python that sets the commands of a batch's agents between
    kernel calls (kinds in `kinds.EXTERNAL`; `ppcrl.optimal.mpc.Mpc`)."""

    #: steps per kernel call: the command it sets is held over them
    every: int

    def before(self, k: int, batch: "Batch") -> None:
        """Set rows EXT_CMD of the batch's P for steps k … k + every − 1."""
        ...


#: agents per run group (the unit of cache blocking and of parallel work)
GROUP_AGENTS = 256


@dataclass
class RawOutput:
    """What the kernel produced. LOG (n_log, n_vars, N), LLOG (n_log, 6, R) or None."""

    batch: Batch
    log_every: int
    log: np.ndarray | None
    leader_log: np.ndarray | None
    wall_time_s: float
    #: what a Python plant logged beside the controller's rows: name → (n_log, N), and its
    #: events (batch column, time s, what); empty and None for the compiled first-order
    #: model
    plant_log: dict[str, np.ndarray] = field(default_factory=dict)
    plant_events: list[tuple[int, float, str]] | None = None
    #: per run, what a controller written in Python reports (kind mpc: its solves)
    controller_report: list[dict] | None = None


def n_log_samples(steps: int, log_every: int) -> int:
    return steps // log_every + 1 if log_every > 0 else 0


def pad_batch(batch: Batch) -> None:
    """Re-home the batch's per-agent and per-run arrays in padded buffers
    (`ppcrl.engine.padding`), where they are not already (`build_batch` allocates them
    there): values are unchanged, and arrays are replaced one at a time so the extra memory
    is at most one array.
    """
    pi = (0, 1, 2, 3, 4, 7, 8)  # P, IP, RP, RIP, SEG, EDGE, EDGEI (not centres, widths)
    params = list(batch.params)
    for j in pi:
        if not is_padded(params[j]):
            params[j] = padded(params[j])
            batch.params = Params(*params)
    state = list(batch.state)
    for j, a in enumerate(state):
        if a.ndim > 1 and not is_padded(a):
            state[j] = padded(a)
            batch.state = State(*state)
    acc = list(batch.acc)
    for j, a in enumerate(acc):
        if not is_padded(a):
            acc[j] = padded(a)
            batch.acc = Acc(*acc)
    del params, state, acc


def tile_lanes(batch: Batch) -> int:
    """Lanes per tile for the batch: T, or one vector's worth for batches smaller than T."""
    return TILE_LANES if batch.n_agents >= TILE_LANES else TILE_LANES_SMALL


def choose_kernel(batch: Batch, lanes: int | None = None):
    """The compiled variant the batch needs: its node count, lanes per tile (`tile_lanes`
    unless given), the fault pre-step and the literal law only if used. Every variant
    computes the same bits for a batch it can run."""
    lanes = lanes or tile_lanes(batch)
    literal = bool((batch.params.IP[L.KIND] == L.LITERAL).any())
    safety = bool((batch.params.RP[L.SAFE_ON] != 0.0).any())
    external = has_external(batch)
    nodes = batch.params.centres.shape[0]
    return tiles_for(nodes, lanes, has_faults(batch), literal, safety, external)


def has_external(batch: Batch) -> bool:
    """Whether the batch's commands come from a controller written in Python (its runs are
    all of kinds in `kinds.EXTERNAL`, or none is: `structure_key` keeps them apart)."""
    return bool(np.isin(batch.params.IP[L.KIND], [KINDS[k] for k in EXTERNAL]).any())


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


def worker_count(n_agents: int, parallel: bool | None = None) -> int:
    """Threads for a batch: one for small batches, every available core for large ones."""
    cpus = available_cores()
    if parallel is None:
        parallel = n_agents >= PARALLEL_MIN_AGENTS
    return max(1, cpus) if parallel else 1


def _split(groups: np.ndarray, RIP: np.ndarray, parts: int) -> list[np.ndarray]:
    """Cut the group boundaries into `parts` contiguous pieces of about equal agent count."""
    g = groups.shape[0] - 1
    if parts <= 1 or g <= 1:
        return [groups]
    ends = RIP[L.R_FIRST, groups[1:] - 1] + RIP[L.R_COUNT, groups[1:] - 1]
    total = float(ends[-1])
    cuts = [0]
    for p in range(1, parts):
        j = int(np.searchsorted(ends, total * p / parts)) + 1
        if cuts[-1] < j < g:
            cuts.append(j)
    cuts.append(g)
    return [groups[a : b + 1] for a, b in itertools.pairwise(cuts)]


def run_batch(
    batch: Batch,
    log_every: int = 0,
    separation_every: int | None = None,
    parallel: bool | None = None,
    progress=None,
    lanes: int | None = None,
    controller: ChunkController | None = None,
) -> RawOutput:
    """Advance a freshly built batch over its whole horizon (the batch's state is updated).

    parallel: None picks threads for large batches, True/False forces them on/off; results
    are the same bits either way. progress: optional callable(steps_done, steps_total)
    called between chunks. lanes: lanes per tile (default `tile_lanes`; same bits).
    separation_every: steps between separation checks (default: the scenario's).
    controller: for a batch of kinds in `kinds.EXTERNAL`, what sets their commands before
    each kernel call (the calls then advance `controller.every` steps each).
    """
    if has_external(batch) != (controller is not None):
        raise ValueError("a batch of kinds in kinds.EXTERNAL needs a controller, others none")
    n, dt = batch.steps, batch.dt
    pad_batch(batch)
    nodes = batch.params.centres.shape[0]
    n_log = n_log_samples(n, log_every)
    nvars = L.NLOG_FIXED + 2 * nodes
    log = np.full((n_log, nvars, batch.n_agents), np.nan) if n_log else np.zeros((1, nvars, 1))
    llog = np.full((n_log, 6, batch.n_runs), np.nan) if n_log else np.zeros((1, 6, 1))
    log = padded(log)
    llog = padded(llog)
    RIP = batch.params.RIP
    steady_from = batch.steady_from
    if separation_every is None:
        separation_every = batch.separation_every
    lanes = lanes or tile_lanes(batch)
    kernel = choose_kernel(batch, lanes)
    chunk = max(1, min(n + 1, 500)) if controller is None else controller.every
    workers = worker_count(batch.n_agents, parallel)
    target = max(lanes, min(GROUP_AGENTS, -(-batch.n_agents // (4 * workers))))
    groups = run_groups(RIP[L.R_FIRST], RIP[L.R_COUNT], target)
    pieces = _split(groups, RIP, 4 * workers if workers > 1 else 1)
    pool = ThreadPoolExecutor(workers) if len(pieces) > 1 else None
    t0 = time.perf_counter()
    try:
        k = 0
        while k <= n:
            k1 = min(n + 1, k + chunk)
            if controller is not None:
                controller.before(k, batch)
            args = (
                k,
                k1,
                n,
                dt,
                steady_from,
                log_every,
                separation_every,
                batch.params,
                batch.state,
                batch.acc,
                (log, llog),
            )
            if pool is None:
                kernel(*args, groups)
            else:
                # the kernel releases the GIL; pieces hold disjoint runs, so threads never
                # touch the same run or agent and the result does not depend on them
                list(pool.map(lambda g, a=args: kernel(*a, g), pieces))
            k = k1
            if progress is not None:
                progress(min(k, n), n)
    finally:
        if pool is not None:
            pool.shutdown()
    wall = time.perf_counter() - t0
    return RawOutput(
        batch=batch,
        log_every=log_every,
        log=log if n_log else None,
        leader_log=llog if n_log else None,
        wall_time_s=wall,
    )
