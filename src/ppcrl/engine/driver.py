"""Drive the kernel over the horizon: chunking, logging buffers, large-formation separation.

Memory with logging off is O(agents): the per-agent state, parameters and streaming
accumulators (a few hundred doubles). Minimum separation is exact (all pairs, inside the
kernel) for runs of up to `SEP_EXACT_MAX` followers and uses a k-d tree (SciPy cKDTree,
O(M log M)) every `separation_every` steps above that.
"""

import os
import time
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from ppcrl.core import layout as L
from ppcrl.core.kernel import advance_parallel, advance_serial
from ppcrl.engine.batch import Batch

SEP_EXACT_MAX = 64
PARALLEL_MIN_AGENTS = 4096


@dataclass
class RawOutput:
    """What the kernel produced. LOG (n_log, n_vars, N), LLOG (n_log, 6, R) or None."""

    batch: Batch
    log_every: int
    log: np.ndarray | None
    leader_log: np.ndarray | None
    wall_time_s: float


def n_log_samples(steps: int, log_every: int) -> int:
    return steps // log_every + 1 if log_every > 0 else 0


def _kd_separation(batch: Batch) -> None:
    S, ALIVE = batch.state[0], batch.state[7]
    RIP = batch.params[3]
    RACC = batch.acc[1]
    for r in range(batch.n_runs):
        if RACC[L.R_DIV_STEP, r] >= 0:
            continue
        a, m = int(RIP[L.R_FIRST, r]), int(RIP[L.R_COUNT, r])
        pos = S[:3, a:a + m][:, ALIVE[a:a + m] == 1.0].T
        if pos.shape[0] < 2:
            continue
        d, _ = cKDTree(pos).query(pos, k=2)
        RACC[L.R_SEP_MIN, r] = min(RACC[L.R_SEP_MIN, r], float(d[:, 1].min()))


def choose_kernel(n_agents: int, parallel: bool | None = None):  # type: ignore[no-untyped-def]
    """The serial kernel for small batches, the multi-threaded one for large ones."""
    if parallel is None:
        parallel = n_agents >= PARALLEL_MIN_AGENTS and (os.cpu_count() or 1) > 1
    return advance_parallel if parallel else advance_serial


def run_batch(batch: Batch, log_every: int = 0, separation_every: int = 1,
              parallel: bool | None = None, progress=None) -> RawOutput:  # type: ignore[no-untyped-def]
    """Advance a freshly built batch over its whole horizon (the batch's state is updated).

    progress: optional callable(steps_done, steps_total) called between chunks.
    """
    n, dt = batch.steps, batch.dt
    nodes = batch.params[5].shape[0]
    n_log = n_log_samples(n, log_every)
    nvars = L.NLOG_FIXED + 2 * nodes
    log = np.full((n_log, nvars, batch.n_agents), np.nan) if n_log else np.zeros((1, nvars, 1))
    llog = np.full((n_log, 6, batch.n_runs), np.nan) if n_log else np.zeros((1, 6, 1))
    max_m = int(batch.params[3][L.R_COUNT].max())
    exact = max_m <= SEP_EXACT_MAX
    steady_from = int(np.ceil((1.0 - batch.runs[0].scenario.sim.steady_fraction) * n))
    kernel = choose_kernel(batch.n_agents, parallel)
    chunk = separation_every if not exact else max(1, min(n + 1, 500))
    t0 = time.perf_counter()
    k = 0
    while k <= n:
        k1 = min(n + 1, k + chunk)
        if not exact and k % separation_every == 0:
            _kd_separation(batch)
        kernel(k, k1, n, dt, steady_from, log_every, separation_every, exact,
               batch.params, batch.state, batch.acc, (log, llog))
        k = k1
        if progress is not None:
            progress(min(k, n), n)
    wall = time.perf_counter() - t0
    return RawOutput(batch=batch, log_every=log_every, log=log if n_log else None,
                     leader_log=llog if n_log else None, wall_time_s=wall)
