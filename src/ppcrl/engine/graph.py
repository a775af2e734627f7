"""The communication graph as the engine uses it: edge arrays with time windows.

A scenario's `[communication]` names a graph (star, chain, tree, or explicit [from, to]
pairs; 0 the leader, 1 … M the followers) and later graphs (`switch`). Here they become
one edge list over the run: (source, receiver) with sources −1 for the leader and 0 … M−1
for followers (batch-local), receivers 0 … M−1, each edge carrying information for
t ∈ [on, off). An edge present in consecutive graphs is one edge whose window spans them,
so what it last delivered carries over a switch. Edges are sorted by receiver (each
follower's in-edges are consecutive) and, for one receiver, by source.
"""

import numpy as np

from ppcrl.scenario.schema import Communication, GraphKind


def generated(kind: GraphKind, m: int) -> np.ndarray:
    """(m, 2) edges (source, receiver) of a generated graph over m followers (0-based,
    −1 the leader): star, chain (−1 → 0 → 1 → …) or binary tree (follower j hears
    (j − 1) // 2, follower 0 the leader)."""
    j = np.arange(m, dtype=np.int64)
    if kind == "star":
        src = np.full(m, -1, dtype=np.int64)
    elif kind == "chain":
        src = j - 1
    else:
        src = (j - 1) // 2
        src[0] = -1
    return np.column_stack([src, j])


def _pairs(kind: GraphKind | None, edges: list[list[int]] | None, m: int) -> np.ndarray:
    if edges is not None:
        return np.array(edges, dtype=np.int64).reshape(-1, 2) - 1  # UAV numbers → 0-based
    return generated(kind or "star", m)


def compile_graph(comm: Communication, m: int) -> tuple[np.ndarray, np.ndarray]:
    """The run's edges (E, 2) int64 (source, receiver) and windows (E, 2) float64
    (on, off in s; off = ∞ for the last graph), sorted by receiver then source."""
    open_: dict[tuple[int, int], float] = {}  # edge → when its window opened
    rows: list[tuple[int, int, float, float]] = []
    for at, _, kind, edges in comm.schedule():
        now = {(int(a), int(b)) for a, b in _pairs(kind, edges, m)}
        for e in [e for e in open_ if e not in now]:
            rows.append((*e, open_.pop(e), at))
        for e in now:
            open_.setdefault(e, at)
    rows.extend((*e, on, np.inf) for e, on in open_.items())
    rows.sort(key=lambda e: (e[1], e[0], e[2]))
    pairs = np.array([(a, b) for a, b, _, _ in rows], dtype=np.int64).reshape(-1, 2)
    windows = np.array([(on, off) for _, _, on, off in rows], dtype=float).reshape(-1, 2)
    return pairs, windows


def consensus_error(err0: np.ndarray, pairs: np.ndarray, windows: np.ndarray) -> np.ndarray:
    """(M, 3) the error each follower's controller sees at t = 0 with neighbour
    information: ω_i = e_i − Σ_j e_j / d_i over its in-neighbours at t = 0 (e the true
    errors (M, 3), a follower neighbour j contributing e_j, the leader 0, d_i the in-degree),
    the normalised consensus error of docs/design.md; a follower without in-edges at t = 0
    sees its true error."""
    out = err0.copy()
    live = windows[:, 0] <= 0.0
    for i in range(err0.shape[0]):
        src = pairs[live & (pairs[:, 1] == i), 0]
        if src.size:
            known = src[src >= 0]
            out[i] = err0[i] - err0[known].sum(axis=0) / src.size
    return out
