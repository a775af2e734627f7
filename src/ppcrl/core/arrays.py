"""The named arrays of a batch, as the compiled driver takes them (rows:
`ppcrl.core.layout`; columns: agents N or runs R). `ppcrl.engine.batch` fills them."""

from typing import NamedTuple

import numpy as np


class Params(NamedTuple):
    """What a batch's runs are given (rows: `ppcrl.core.layout`)."""

    P: np.ndarray  # (NP, N) per-agent parameters
    IP: np.ndarray  # (NI, N) per-agent integers
    RP: np.ndarray  # (NRP, R) per-run parameters
    RIP: np.ndarray  # (NRI, R) per-run integers
    SEG: np.ndarray  # (S, 4, R) leader segments
    centres: np.ndarray  # (L, 3), or (L, 6) = [c, c] with the literal law
    widths: np.ndarray  # (L,)
    EDGE: np.ndarray  # (NEDGE, E) edge windows (s); E ≥ 1 (a dummy edge without a graph)
    EDGEI: np.ndarray  # (NEDGEI, E) edge sources


class State(NamedTuple):
    """What the engine advances."""

    S: np.ndarray  # (6, N) follower state x, y, z, v, ψ, θ
    CA: np.ndarray  # (L, 3, N) actor weights
    CC: np.ndarray  # (L, 3, N) critic weights
    PH: np.ndarray  # (N,) Ψ̂
    CMD: np.ndarray  # (3, N) last command (v*, ψ*, θ*)
    NAV: np.ndarray  # (NNAV, N) the sensor's drift, the last fix and the navigation filter
    # (one dummy column in a batch without faults, where `measure` never runs)
    PKT: np.ndarray  # (7, N) last leader packet received and its time
    ALIVE: np.ndarray  # (N,) 1 flying, 0 lost, −1 non-finite
    MH: np.ndarray  # (Dm, 3, N) measurement history (sensor delay)
    LS: np.ndarray  # (6, R) leader state
    GUST: np.ndarray  # (3, R) turbulence state (m/s)
    LH: np.ndarray  # (Dl, 6, R) leader history (link delay)
    RW: np.ndarray  # (9, R) the run's wind at t, t + dt/2, t + dt (scratch)
    EPKT: np.ndarray  # (7, E) last packet each edge delivered (x … θ of its source, time; −1: none)
    AH: np.ndarray  # (Dh, 6, N) agents' state history (the edges' delay)


class Acc(NamedTuple):
    """Streaming accumulators (rows: `ppcrl.core.layout`)."""

    ACC: np.ndarray  # (NACC, N)
    RACC: np.ndarray  # (NRACC, R)
