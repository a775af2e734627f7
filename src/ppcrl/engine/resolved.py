"""`Resolved`: the numbers of one run, as `ppcrl.engine.setup.resolve` makes them.

Its own module, importing NumPy alone, so that a process which only reads results (the
drawer, which unpickles a Result) need not import the engine and Numba.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from ppcrl.scenario.schema import Scenario


@dataclass(frozen=True)
class Resolved:
    """Numbers of one run. M followers, L RBF nodes; arrays are read-only (a scenario is
    resolved once and its Resolved may be shared)."""

    scenario: Scenario
    kind: str  # controller variant
    dt: float  # step (s)
    steps: int  # steps over the horizon
    steady_from: int  # first step of the steady window
    separation_every: int  # steps between separation checks
    offsets: np.ndarray  # (M, 3) slots p_ir (m): north/east/up, or forward/right/up
    # when frame_leader (the slot turns with the leader's course)
    init: np.ndarray  # (M, 6) x, y, z, v, ψ, θ (m, m/s, rad)
    mu0: np.ndarray  # (M, 3) funnel μ₀ (m)
    critic0: np.ndarray  # (M, L) initial critic weights (replicated over 3 outputs)
    actor0: np.ndarray  # (M, L)
    delta_eta: np.ndarray  # (M, 3) 1/s
    dist: np.ndarray  # (M, 30) disturbance rows (see core.layout.DIST)
    centres: np.ndarray  # (L, 3)
    widths: np.ndarray  # (L,)
    lost_at: np.ndarray  # (M,) s, inf = never
    keys: np.ndarray  # (M,) int64 random keys
    run_key: int
    frame_leader: bool = False
    #: with frame_leader, the slot also pitches with the leader (`formation.pitch`)
    frame_pitch: bool = False
    #: the funnel's rate ρ (1/s): `funnel.rho`, or the one "auto" picked
    #: (`ppcrl.engine.limits.check`)
    rho: float = 0.5
    #: the leader's path as the engine flies it: (start s, speed m/s, course rate rad/s,
    #: pitch rad) rows (`ppcrl.engine.path.segments`: ramps and missions compiled)
    segments: tuple[tuple[float, float, float, float], ...] = ()
    #: neighbour information (`communication.information`): the controller's error is the
    #: consensus error over `edges` (E, 2) (source, receiver; −1 the leader) in their
    #: windows (E, 2) (on, off s), `ppcrl.engine.graph`; without it both are empty
    neighbours: bool = False
    edges: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), dtype=np.int64))
    edge_windows: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    #: with a converged navigation filter, (M, 3, 3) each UAV's starting estimate error
    #: per axis (position m, velocity disturbance m/s, drift m); else zeros
    nav_error0: np.ndarray = field(default_factory=lambda: np.zeros((0, 3, 3)))

    @property
    def count(self) -> int:
        return int(self.offsets.shape[0])
