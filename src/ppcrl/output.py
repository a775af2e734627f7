"""`ppcrl run`: simulate and write a run directory atomically.

Everything is written into a temporary sibling directory and moved into place at the end,
so invalid input leaves nothing behind and a reader never sees a half-written DIR.
"""

import math
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.table import Table
from rich.text import Text

from ppcrl import provenance, run_folder
from ppcrl.core.layout import KINDS
from ppcrl.engine import preflight
from ppcrl.engine.preflight import Estimate
from ppcrl.engine.simulate import simulate
from ppcrl.errors import ScenarioError, printable
from ppcrl.forked import Job, Standby
from ppcrl.result import Result
from ppcrl.scenario import load_scenario, scenario_toml
from ppcrl.scenario.load import Overrides
from ppcrl.scenario.schema import Scenario
from ppcrl.scenario.suspicious import suspicious
from ppcrl.writers import write_acmi_file, write_metrics, write_timeseries


@dataclass(frozen=True)
class RunOptions:
    acmi: bool = True
    acmi_zip: bool = False
    acmi_rate_hz: float = 20.0
    figures: bool = True


def verdict(metrics: dict[str, Any], min_separation_m: float) -> tuple[str, bool]:
    """(one line on how the run went, whether it held: funnel kept, no pair closer than
    min_separation_m, not diverged)."""
    if metrics["diverged"]:
        return f"verdict: DIVERGED at t = {metrics['diverged_time_s']:.2f} s", False
    ratio, bad = metrics["max_funnel_ratio"], metrics["funnel_violations"]
    held = bad == 0
    text = (
        f"funnel held (worst |ω|/ζ {ratio:.3f})"
        if held
        else f"funnel LEFT (worst |ω|/ζ {ratio:.3g}, {bad} violating samples)"
    )
    sep = metrics.get("min_separation_m")
    if sep is None:
        return f"verdict: {text}; one follower, no closest approach", held
    close = sep < min_separation_m
    text += f"; closest approach {sep:.2f} m"
    text += (
        f" BELOW the {min_separation_m:g} m limit" if close else f" (limit {min_separation_m:g} m)"
    )
    return f"verdict: {text}", held and not close


def summary_table(res: Result) -> Table:
    m = res.metrics
    title = f"{printable(res.scenario.name)} · {res.resolved.kind} · {m['steps']} steps"
    table = Table(title=Text(title, style="italic"))
    # short titles: the table fits 80 columns
    for col in ("UAV", "RMSE m", "steady m", "max ω/ζ", "viol.", "conv. s", "energy m²/s"):
        table.add_column(col, justify="right")

    def row(name: str, d: dict[str, Any]) -> None:
        conv = d["convergence_time_s"]
        table.add_row(
            name,
            f"{d['rmse']:.4g}",
            f"{d['steady_rmse']:.3g}",
            f"{d['max_funnel_ratio']:.3f}",
            str(d["funnel_violations"]),
            "never" if conv is None else f"{conv:.2f}",
            f"{d['control_energy']:.4g}",
        )

    for d in m.get("per_uav", [])[:20]:
        row(str(d["uav"]), d)
    row("all", m)
    sep = m["min_separation_m"]
    table.caption = f"min separation {sep:.2f} m" if sep is not None else None
    return table


def mpc_line(mpc: dict[str, Any]) -> str:
    """One line on the kind mpc's solves: count, fallbacks, compute per step and solve."""
    c = mpc["compute"]
    return (
        f"mpc: {mpc['solves']} solves, {mpc['fallbacks']} fallbacks; compute "
        f"{c['per_step_ms']:.3g} ms per step, {c['per_solve_ms_median']:.3g} ms per solve "
        f"(median; p99 {c['per_solve_ms_p99']:.3g})"
    )


def prepare(
    name_or_path: str,
    controller: str | None = None,
    overrides: Overrides = None,
    options: RunOptions | None = None,
    unset: Sequence[str] = (),
) -> tuple[Scenario, Estimate]:
    """Everything `ppcrl run` checks before it starts, writing nothing: the options, the
    scenario (schema, funnel, resolution) and the memory pre-flight. `ppcrl validate` runs
    exactly this, so it says ok when `run` would start. The scenario returned flies
    `controller` when one is given (so its scenario.toml reruns what ran)."""
    opts = options or RunOptions()
    if controller is not None and controller not in KINDS:
        raise ScenarioError("--controller", f"must be one of {', '.join(KINDS)}")
    if not (math.isfinite(opts.acmi_rate_hz) and opts.acmi_rate_hz > 0):
        raise ScenarioError("--acmi-rate", "must be > 0 and finite")
    scenario = load_scenario(name_or_path, overrides, unset)
    if opts.acmi and opts.acmi_rate_hz * scenario.sim.duration < 1:
        raise ScenarioError(
            "--acmi-rate",
            f"must give at least one frame over the run (≥ {1 / scenario.sim.duration:.3g} "
            f"for {scenario.sim.duration:g} s)",
        )
    if controller is not None and controller != scenario.controller.kind:
        scenario = with_controller(scenario, controller)
    return scenario, preflight.check(scenario, outputs=True)


@contextmanager
def _status(console: Console | None, first: str) -> Iterator[Callable[[str], None]]:
    """A transient one-line status on a terminal (nothing elsewhere); yields its updater."""
    if console is None or not console.is_terminal:
        yield lambda text: None
        return
    with console.status(first) as status:
        yield lambda text: status.update(text)


def with_controller(scenario: Scenario, kind: str) -> Scenario:
    """The scenario with controller.kind = kind (validated, like any override)."""
    from ppcrl.scenario.load import apply_overrides, validate

    return validate(apply_overrides(scenario.model_dump(mode="python"), {"controller.kind": kind}))


def run_to_dir(
    name_or_path: str,
    out: Path | None,
    controller: str | None = None,
    overrides: Overrides = None,
    options: RunOptions | None = None,
    console: Console | None = None,
    unset: Sequence[str] = (),
    on_warning: Callable[[list[str]], None] | None = None,
    drawer: Standby | None = None,
) -> dict[str, Any]:
    """Load, simulate and write DIR (metrics.json, scenario.toml, time series, figures, ACMI).

    out: the run folder (see `ppcrl.run_folder` for what it may be); None for a fresh
    runs/<scenario>-<controller>-<n>. The metrics returned carry "out", the folder written.
    drawer: a `ppcrl.drawer.start()` forked earlier (the CLI forks it before importing
    this module), owned from here on; None starts one now when there are figures to draw.

    Raises ScenarioError before anything is written (input, memory, --out); a diverged run
    is still written. Interrupted (an exception, Ctrl-C, SIGTERM through the CLI), it leaves
    nothing of its own behind.
    """
    opts = options or RunOptions()
    if drawer is None and opts.figures:
        from ppcrl.drawer import start

        drawer = start()  # imports and warms up while the run is loaded and simulated
    try:
        scenario, est = prepare(name_or_path, controller, overrides, opts, unset)
        if on_warning is not None:
            on_warning(suspicious(scenario, opts.acmi_rate_hz if opts.acmi else None))
        kind = scenario.controller.kind
        out = run_folder.default_out(scenario.name, kind) if out is None else Path(out)
        spot = run_folder.reserve(out)
    except BaseException:
        if drawer is not None:
            drawer.cancel()
        raise
    tmp = spot.tmp
    try:
        if console is not None and est.seconds > 30:
            console.print(
                f"estimated: {est.steps * est.uavs:.3g} agent-steps, about "
                f"{est.seconds / 60:.0f} min and {preflight.size(est.bytes)} of memory",
                markup=False,
            )
        with _status(console, "compiling or loading the engine, then simulating") as stage:
            res = simulate(scenario)
            res.metrics["provenance"] = provenance.record(kind, scenario.sim.seed)
            write_outputs(res, scenario, tmp, opts, stage, drawer)
        run_folder.put_in_place(spot)
    except BaseException:
        if drawer is not None:
            drawer.cancel()  # before the folder goes: nothing of it is written after
        run_folder.discard(spot)
        raise
    if console is not None:
        console.print(summary_table(res))
        if "mpc" in res.metrics:
            console.print(mpc_line(res.metrics["mpc"]), markup=False, highlight=False)
        console.print(f"wrote {printable(str(out))}", markup=False, highlight=False)
    line, held = verdict(res.metrics, scenario.safety.min_separation_m)
    if console is not None:
        console.print(line, markup=False, highlight=False)
    return {**res.metrics, "out": str(out), "held": held}


def write_outputs(
    res: Result,
    scenario: Scenario,
    tmp: Path,
    opts: RunOptions,
    stage: Callable[[str], None] = lambda text: None,
    drawer: Standby | None = None,
) -> None:
    """The files of a run folder into `tmp`: metrics.json, scenario.toml, the time series,
    the figures and 3-D views, the Tacview file (as `opts` asks); stage(text) before each
    slow one. The figures and views are drawn by `drawer` (`ppcrl.drawer.start()`, owned
    from here on), or by a child forked now when it is None or the time series is large,
    while this process writes the rest."""
    if drawer is not None and not opts.figures:
        drawer.cancel()
        drawer = None
    drawing: Standby | Job | None = None
    try:
        write_metrics(tmp / "metrics.json", res.metrics)
        (tmp / "scenario.toml").write_text(scenario_toml(scenario), encoding="utf-8")
        if res.log is None or not res.finite.any():
            if drawer is not None:
                drawer.cancel()
            return
        if opts.figures:
            stage("drawing the figures, writing the time series")
            drawing, drawer = _hand_over(res, tmp, drawer), None
        write_timeseries(res, tmp / "timeseries.parquet")
        if opts.acmi:
            name = "flight.zip.acmi" if opts.acmi_zip else "flight.acmi"
            write_acmi_file(res, tmp / name, opts.acmi_rate_hz, opts.acmi_zip)
        if drawing is not None:
            stage("drawing the figures")
            drawing.join()
    except BaseException:
        for job in (drawer, drawing):
            if job is not None:
                job.cancel()
        raise


#: a time series above this is not pickled to a drawer forked before the run: a child
#: forked after it shares the Result with this process instead of a copy (B)
PICKLE_MAX_BYTES = 64 * 2**20


def _hand_over(res: Result, tmp: Path, drawer: Standby | None) -> Standby | Job:
    """The drawing of `res` into `tmp` under way: given to `drawer` when there is one and
    the time series is small, else (drawer cancelled) by a child forked now."""
    from ppcrl.drawer import draw

    size = sum(a.nbytes for a in (res.log, res.leader_log) if a is not None)
    if drawer is not None and size <= PICKLE_MAX_BYTES:
        drawer.give((res, tmp))
        return drawer
    if drawer is not None:
        drawer.cancel()
    return Job(lambda: draw(res, tmp))


def redraw(run_dir: Path) -> list[str]:
    """Redraw figures/ and the 3-D views of a ppcrl run folder from its time series; the
    folder's marker is updated. ScenarioError if it is not a run folder ppcrl wrote."""
    from ppcrl.run_folder import load_run, mark, ours

    run_dir = Path(run_dir)
    if not run_dir.is_dir() or not ours(run_dir):
        raise ScenarioError("run folder", f"{run_dir} is not a ppcrl run folder")
    res = load_run(run_dir)
    if res.log is None or not res.finite.any():
        raise ScenarioError("run folder", f"{run_dir} has no time series to draw")
    from ppcrl.drawer import draw
    from ppcrl.figures import FIGURES

    draw(res, run_dir)  # two processes, as a run draws them
    mark(run_dir)
    return [str(run_dir / "figures" / f"{stem}.png") for stem in (*FIGURES, "trajectories_3d")]
