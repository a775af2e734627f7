"""The result of one run: metrics, named time-series arrays, `to_pandas()` and `plot()`."""

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ppcrl.core import layout as L

if TYPE_CHECKING:
    from pathlib import Path

    import pandas as pd
    from matplotlib.figure import Figure

    from ppcrl.engine.setup import Resolved

LEADER_NAMES = ("x", "y", "z", "v", "psi", "theta")

#: the unit of each time-series column (angles in rad in every output; only scenario files
#: take degrees, in the fields named *_deg); weights and transformed errors are unitless
UNITS: dict[str, str] = {
    "t": "s",
    "uav": "1-based follower number, as in figures and tables",
    **dict.fromkeys(("x", "y", "z"), "m (x north, y east, z up)"),
    **dict.fromkeys(("v", "v_cmd"), "m/s"),
    **dict.fromkeys(("psi", "theta", "psi_cmd", "theta_cmd"), "rad"),
    **dict.fromkeys(("omega_x", "omega_y", "omega_z", "zeta_x", "zeta_y", "zeta_z"), "m"),
    **dict.fromkeys(("e_x", "e_y", "e_z"), "1 (transformed error)"),
    "psi_hat": "1",
    "actor_norm": "1",
    "critic_norm": "1",
    "cost_V": "1",
    "actor_out_norm": "1",
    # a 6-DOF plant's (`Result.plant_log`)
    **dict.fromkeys(
        ("roll", "pitch", "heading", "alpha", "beta", "elevator", "aileron", "rudder"), "rad"
    ),
    "throttle": "1 (0–1)",
}


def unit(column: str) -> str:
    """The unit of a `Result.to_pandas()` column (leader_* as their follower names)."""
    name = column.removeprefix("leader_")
    if name.startswith(("wa_", "wc_")):
        return "1"
    return UNITS.get(name, "1")


@dataclass(repr=False)
class Result:
    """One simulated run (made by `simulate`, or read back by `load_run`).

    Parameters
    ----------
    resolved : Resolved
        The scenario as it ran (`ppcrl.engine.setup.resolve`): controller kind, follower
        count M, RBF centres, the scenario itself.
    metrics : dict
        The metrics.json dict (see `ppcrl.metrics`).
    log : ndarray, shape (T, n_vars, M), or None
        Follower samples every `log_every` steps, rows named by `var_names` (units:
        `UNITS`); None when logging was off.
    leader_log : ndarray, shape (T, 6), or None
        The leader's x, y, z (m), v (m/s), ψ, θ (rad) at the same samples.
    dt : float
        The integration step (s).
    log_every : int
        Steps between samples (0: none logged).
    plant_log : dict of str to ndarray, shape (T, M)
        What a 6-DOF plant logged (see below); empty for the first-order model.
    """

    resolved: "Resolved"
    metrics: dict[str, Any]
    log: np.ndarray | None
    leader_log: np.ndarray | None
    dt: float
    log_every: int
    #: what a 6-DOF plant logged at the same samples, name → (T, M): roll, pitch and
    #: heading (rad), alpha, beta (rad), throttle (0–1), elevator, aileron, rudder (rad);
    #: empty for the first-order model
    plant_log: dict[str, np.ndarray] = field(default_factory=dict)
    _cache: dict[str, Any] = field(default_factory=dict, repr=False)

    def __repr__(self) -> str:
        m = self.metrics
        samples = 0 if self.log is None else int(self.log.shape[0])
        return (
            f"Result(scenario={self.scenario.name!r}, controller={self.resolved.kind!r}, "
            f"followers={self.resolved.count}, steps={m.get('steps')}, samples={samples}, "
            f"diverged={m.get('diverged')}, max_funnel_ratio={m.get('max_funnel_ratio')})"
        )

    @property
    def scenario(self):
        """The `Scenario` that ran (its controller kind included)."""
        return self.resolved.scenario

    @property
    def nodes(self) -> int:
        """RBF nodes per follower (the actor's and the critic's weights each)."""
        return int(self.resolved.centres.shape[0])

    @property
    def var_names(self) -> tuple[str, ...]:
        """The names of `log`'s rows: `ppcrl.core.layout.LOG_NAMES_FIXED`, then the actor's
        weights wa_1 … and the critic's wc_1 … (one per node)."""
        n = self.nodes
        return (
            *L.LOG_NAMES_FIXED,
            *(f"wa_{j + 1}" for j in range(n)),
            *(f"wc_{j + 1}" for j in range(n)),
        )

    @property
    def t(self) -> np.ndarray:
        """(T,) sample times (s)."""
        if self.log is None:
            return np.zeros(0)
        return np.arange(self.log.shape[0]) * self.dt * self.log_every

    @property
    def valid(self) -> np.ndarray:
        """(T,) mask of samples that were written (a diverged run stops early)."""
        if self.log is None:
            return np.zeros(0, dtype=bool)
        return np.isfinite(self.log[:, 0, :]).any(axis=1)

    @property
    def finite(self) -> np.ndarray:
        """(T,) the samples up to the last one whose every written value is finite.

        A follower's columns are NaN where it is not flying (lost); a NaN in its state, an
        infinity anywhere, or a non-finite leader value ends the prefix (the samples a diverging run
        logged before it stopped). Every writer (time series, figures, views, ACMI) uses it.
        """
        if "finite" not in self._cache:
            self._cache["finite"] = self._finite_prefix()
        return self._cache["finite"]

    def drawable(self, max_distance_m: float = 1e7) -> np.ndarray:
        """The samples Tacview and the 3-D views can show.

        Parameters
        ----------
        max_distance_m : float
            The farthest a position may lie from the origin (m).

        Returns
        -------
        numpy.ndarray
            (T,) bool: the `finite` prefix, cut where a pitch leaves [-π/2, π/2] or a
            position lies farther than `max_distance_m` (only a diverging run gets there).
        """
        ok = self.finite.copy()
        if not ok.any():
            return ok
        pos = np.stack([self.series(c) for c in ("x", "y", "z")], axis=-1)
        lead = np.column_stack([self.leader(c) for c in ("x", "y", "z")])
        with np.errstate(invalid="ignore"):
            far = (np.abs(pos) > max_distance_m).any(axis=2).any(axis=1)
            far |= (np.abs(lead) > max_distance_m).any(axis=1)
            steep = (np.abs(self.series("theta")) > np.pi / 2).any(axis=1)
            steep |= np.abs(self.leader("theta")) > np.pi / 2
        bad = np.flatnonzero(far | steep)
        if bad.size:
            ok[bad[0] :] = False
        return ok

    def _finite_prefix(self) -> np.ndarray:
        if self.log is None or self.leader_log is None:
            return np.zeros(0, dtype=bool)
        n = self.log.shape[0]
        good = np.ones(n, dtype=bool)
        chunk = max(1, 2**22 // max(1, self.log[0].size))  # bounded temporaries
        for k in range(0, n, chunk):
            part = self.log[k : k + chunk]
            written = ~np.isnan(part).all(axis=1)  # (c, M): the follower flew then
            # a written follower's state non-finite, or an infinity anywhere; a NaN only in
            # the controller's columns is a controller that left no values (a killed
            # flight controller of `ppcrl.hil`): its samples stay
            state = part[:, L.LOG_STATE : L.LOG_STATE + 6, :]
            broken = (~np.isfinite(state) & written[:, None, :]).any(axis=(1, 2))
            broken |= np.isinf(part).any(axis=(1, 2))
            bad = np.flatnonzero(broken | ~written.any(axis=1))
            if bad.size:
                good[k + bad[0] :] = False
                break
        lead_bad = np.flatnonzero(~np.isfinite(self.leader_log).all(axis=1))
        if lead_bad.size:
            good[lead_bad[0] :] = False
        return good

    def series(self, name: str) -> np.ndarray:
        """One follower variable over time.

        Parameters
        ----------
        name : str
            A name of `var_names`, e.g. 'omega_x', 'psi_hat', 'wa_3' (units: `UNITS`).

        Returns
        -------
        numpy.ndarray
            (T, M) samples; NaN where a follower is not flying or after a divergence.
        """
        if self.log is None:
            raise ValueError("this result has no time series (run with log_every > 0)")
        return self.log[:, self.var_names.index(name), :]

    def leader(self, name: str) -> np.ndarray:
        """One leader variable over time.

        Parameters
        ----------
        name : str
            x, y, z (m), v (m/s), psi or theta (rad).

        Returns
        -------
        numpy.ndarray
            (T,) samples.
        """
        if self.leader_log is None:
            raise ValueError("this result has no time series (run with log_every > 0)")
        return self.leader_log[:, LEADER_NAMES.index(name)]

    def attitude_errors(self) -> dict[str, np.ndarray]:
        """Speed, course and pitch relative to the leader (the paper's Fig. 4).

        Returns
        -------
        dict of str to numpy.ndarray
            'dv' (m/s), 'dpsi' (rad, wrapped to [−π, π)), 'dtheta' (rad), each (T, M).
        """
        dv = self.series("v") - self.leader("v")[:, None]
        dpsi = self.series("psi") - self.leader("psi")[:, None]
        dpsi = (dpsi + np.pi) % (2 * np.pi) - np.pi
        dth = self.series("theta") - self.leader("theta")[:, None]
        return {"dv": dv, "dpsi": dpsi, "dtheta": dth}

    def columns(self) -> dict[str, np.ndarray]:
        """The time series as named columns of a long table (what `to_pandas` holds).

        Returns
        -------
        dict of str to ndarray
            Each (N,), N = finite samples × UAVs, one row per (sample, UAV): t (s), uav
            (from 1), every logged variable, a 6-DOF plant's columns (`plant_log`) and the
            leader's (leader_x …); units in `UNITS` (`unit(column)`).
        """
        if self.log is None or self.leader_log is None:
            raise ValueError("this result has no time series (run with log_every > 0)")
        keep = self.finite
        log = self.log[keep]
        leader_log = self.leader_log
        t_n, _, m = log.shape
        cols: dict[str, np.ndarray] = {
            "t": np.repeat(self.t[keep], m),
            "uav": np.tile(np.arange(1, m + 1), t_n),
        }
        for j, name in enumerate(self.var_names):
            cols[name] = log[:, j, :].reshape(-1)
        for name, arr in self.plant_log.items():
            cols[name] = arr[keep].reshape(-1)
        for j, name in enumerate(LEADER_NAMES):
            cols[f"leader_{name}"] = np.repeat(leader_log[keep, j], m)
        return cols

    def to_pandas(self) -> "pd.DataFrame":
        """The time series as a long table.

        Returns
        -------
        pandas.DataFrame
            `columns()`: one row per (finite sample, UAV).
        """
        import pandas as pd

        return pd.DataFrame(self.columns())

    def plot(self) -> dict[str, "Figure"]:
        """The paper-style figures (analogues of Figs 3–7); nothing is written.

        Returns
        -------
        dict of str to matplotlib.figure.Figure
            By name: fig3_position_errors, …, fig7_adaptive.
        """
        from ppcrl.figures import run_figures

        return run_figures(self)

    def save_figures(self, out_dir: "str | Path") -> list[str]:
        """Write `plot()`'s figures as PNG files.

        Parameters
        ----------
        out_dir : str or Path
            The folder to write into.

        Returns
        -------
        list of str
            The paths written.
        """
        from ppcrl.figures import save_figures

        return save_figures(self, out_dir)
