"""Public entry points: simulate one scenario, or many runs batched through one kernel."""

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from ppcrl.core import layout as L
from ppcrl.core.kinds import KINDS
from ppcrl.engine.batch import build_batch, fault_signature, structure_key
from ppcrl.engine.driver import has_external, run_batch
from ppcrl.engine.setup import Resolved, resolve
from ppcrl.errors import ScenarioError
from ppcrl.metrics import run_metrics
from ppcrl.result import Result
from ppcrl.scenario.schema import Scenario

if TYPE_CHECKING:
    from ppcrl.engine.python_driver import Plant


def _results(raw, wall_share: float) -> list[Result]:
    b = raw.batch
    ACC, RACC = b.acc
    RIP = b.params.RIP
    out = []
    for j, r in enumerate(b.runs):
        a, m = int(RIP[L.R_FIRST, j]), int(RIP[L.R_COUNT, j])
        metrics = run_metrics(ACC[:, a : a + m], RACC[:, j], b.dt, b.steps, wall_share)
        metrics["funnel_rho"] = r.rho  # `funnel.rho`, or what "auto" picked
        if raw.controller_report is not None:  # a Python controller's (kind mpc)
            metrics["mpc"] = raw.controller_report[j]
        if raw.plant_events is not None:  # a Python plant's, with or without logging
            metrics["plant_events"] = [
                {"uav": c - a + 1, "t_s": t, "what": what}
                for c, t, what in raw.plant_events
                if a <= c < a + m
            ]
        log = raw.log[:, :, a : a + m] if raw.log is not None else None
        llog = raw.leader_log[:, :, j] if raw.leader_log is not None else None
        out.append(
            Result(
                resolved=r,
                metrics=metrics,
                log=log,
                leader_log=llog,
                dt=b.dt,
                log_every=raw.log_every,
                plant_log={k: v[:, a : a + m] for k, v in raw.plant_log.items()},
            )
        )
    return out


def _check_kind(controller: str | None) -> None:
    if controller is not None and controller not in KINDS:
        raise ScenarioError("controller", f"must be one of {', '.join(KINDS)}, not {controller!r}")


def simulate_runs(
    runs: Sequence[Resolved | Scenario],
    log_every: int = 0,
    parallel: bool | None = None,
    progress=None,
    plant: "Plant | None" = None,
) -> list[Result]:
    """Simulate many runs, batching those that share a structure.

    Parameters
    ----------
    runs : sequence of Scenario or Resolved
        The runs (a Scenario runs its own controller.kind; `ppcrl.engine.setup.resolve`
        gives a Resolved with another kind).
    log_every : int
        Log every n-th step (0: no time series).
    parallel : bool, optional
        Threads over tiles (default: when the batch is large enough).
    plant : Plant, optional
        A plant written in Python (`ppcrl.engine.python_driver.Plant`) instead of the
        compiled first-order model; the runs then go through the Python-level driver.

    Returns
    -------
    list of Result
        In input order; wall_time_s of each is its batch's wall time divided by its runs.
    """
    resolved = [resolve(r) if isinstance(r, Scenario) else r for r in runs]
    groups: dict[tuple, list[int]] = {}
    for idx, r in enumerate(resolved):
        groups.setdefault(structure_key(r), []).append(idx)
    results: list[Result | None] = [None] * len(resolved)
    for idxs in groups.values():
        # runs with the same fault models next to each other: the fault pre-step's branches
        # then go the same way lane after lane (results do not depend on the order)
        idxs.sort(key=lambda i: fault_signature(resolved[i]))
        batch = build_batch([resolved[i] for i in idxs])
        own = plant
        if own is None and resolved[idxs[0]].scenario.plant.kind == "jsbsim":
            from ppcrl.plants.jsbsim_plant import JSBSimPlant

            own = JSBSimPlant.for_batch(batch)
        if own is None and has_external(batch):
            from ppcrl.optimal.mpc import Mpc

            ctl = Mpc(batch)
            raw = run_batch(
                batch, log_every=log_every, parallel=parallel, progress=progress, controller=ctl
            )
            raw.controller_report = ctl.report(batch)
        elif own is None:
            raw = run_batch(batch, log_every=log_every, parallel=parallel, progress=progress)
        else:
            from ppcrl.engine.python_driver import run_python

            raw = run_python(batch, own, log_every=log_every)
        for i, res in zip(idxs, _results(raw, raw.wall_time_s / len(idxs)), strict=True):
            results[i] = res
    return [r for r in results if r is not None]


def simulate(
    scenario: "Scenario | str | Path",
    controller: str | None = None,
    log_every: int | None = None,
    plant: "Plant | None" = None,
) -> Result:
    """Simulate one scenario.

    Parameters
    ----------
    scenario : Scenario, or a built-in name or TOML path
        What to fly (a name or path is loaded with `ppcrl.load_scenario`).
    controller : str, optional
        Another controller variant: one of `ppcrl.core.kinds.KINDS` (a ScenarioError, a
        ValueError, lists them otherwise).
    log_every : int, optional
        Override of ``sim.log_every`` (0 disables the time series).
    plant : Plant, optional
        See `simulate_runs`.

    Returns
    -------
    Result
        Metrics, time series, `to_pandas()`, `plot()`.
    """
    if isinstance(scenario, str | Path):
        from ppcrl.scenario.load import load_scenario

        scenario = load_scenario(scenario)
    if not isinstance(scenario, Scenario):
        raise TypeError(f"scenario must be a Scenario, a name or a path, not {type(scenario)}")
    _check_kind(controller)
    r = resolve(scenario, controller)
    every = scenario.sim.log_every if log_every is None else log_every
    return simulate_runs([r], log_every=every, plant=plant)[0]
