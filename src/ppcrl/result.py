"""The result of one run: metrics, named time-series arrays, `to_pandas()` and `plot()`."""

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ppcrl.core import layout as L

if TYPE_CHECKING:
    import pandas as pd

    from ppcrl.engine.setup import Resolved

LEADER_NAMES = ("x", "y", "z", "v", "psi", "theta")


@dataclass
class Result:
    """One simulated run.

    metrics: the metrics.json dict (see `ppcrl.metrics`).
    log: (T, n_vars, M) follower samples every `log_every` steps, rows named by `var_names`,
         or None when logging was off; leader_log: (T, 6) leader x, y, z, v, ψ, θ.
    """

    resolved: "Resolved"
    metrics: dict[str, Any]
    log: np.ndarray | None
    leader_log: np.ndarray | None
    dt: float
    log_every: int
    _cache: dict[str, Any] = field(default_factory=dict, repr=False)

    @property
    def scenario(self):
        return self.resolved.scenario

    @property
    def nodes(self) -> int:
        return int(self.resolved.centres.shape[0])

    @property
    def var_names(self) -> tuple[str, ...]:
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

    def series(self, name: str) -> np.ndarray:
        """(T, M) samples of one follower variable, e.g. 'omega_x', 'psi_hat', 'wa_3'."""
        if self.log is None:
            raise ValueError("this result has no time series (run with log_every > 0)")
        return self.log[:, self.var_names.index(name), :]

    def leader(self, name: str) -> np.ndarray:
        """(T,) samples of a leader variable: x, y, z, v, psi, theta."""
        if self.leader_log is None:
            raise ValueError("this result has no time series (run with log_every > 0)")
        return self.leader_log[:, LEADER_NAMES.index(name)]

    def attitude_errors(self) -> dict[str, np.ndarray]:
        """(T, M) Δv (m/s), wrapped Δψ (rad), Δθ (rad) relative to the leader (Fig. 4)."""
        dv = self.series("v") - self.leader("v")[:, None]
        dpsi = self.series("psi") - self.leader("psi")[:, None]
        dpsi = (dpsi + np.pi) % (2 * np.pi) - np.pi
        dth = self.series("theta") - self.leader("theta")[:, None]
        return {"dv": dv, "dpsi": dpsi, "dtheta": dth}

    def to_pandas(self) -> "pd.DataFrame":
        """Long table: one row per (sample, UAV) with t, uav and every logged variable."""
        import pandas as pd

        if self.log is None or self.leader_log is None:
            raise ValueError("this result has no time series (run with log_every > 0)")
        keep = self.valid
        log = self.log[keep]
        leader_log = self.leader_log
        t_n, _, m = log.shape
        cols: dict[str, np.ndarray] = {
            "t": np.repeat(self.t[keep], m),
            "uav": np.tile(np.arange(1, m + 1), t_n),
        }
        for j, name in enumerate(self.var_names):
            cols[name] = log[:, j, :].reshape(-1)
        for j, name in enumerate(LEADER_NAMES):
            cols[f"leader_{name}"] = np.repeat(leader_log[keep, j], m)
        return pd.DataFrame(cols)

    def plot(self, out_dir: str) -> list[str]:
        """Write the paper-style figures (Figs 3–7 analogues) as PNG files; return paths."""
        from ppcrl.figures import run_figures

        return run_figures(self, out_dir)
