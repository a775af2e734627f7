"""`ppcrl run`: simulate and write a run directory atomically.

Everything is written into a temporary sibling directory and moved into place at the end,
so invalid input leaves nothing behind and a reader never sees a half-written DIR.
"""

import json
import math
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from rich.console import Console
from rich.table import Table
from rich.text import Text

from ppcrl import provenance, run_folder
from ppcrl.core.layout import KINDS
from ppcrl.engine import preflight
from ppcrl.engine.preflight import Estimate
from ppcrl.engine.simulate import simulate
from ppcrl.errors import ScenarioError, printable
from ppcrl.result import Result
from ppcrl.scenario import load_scenario, scenario_toml
from ppcrl.scenario.load import Overrides
from ppcrl.scenario.schema import Scenario
from ppcrl.scenario.suspicious import suspicious


@dataclass(frozen=True)
class RunOptions:
    acmi: bool = True
    acmi_zip: bool = False
    acmi_rate_hz: float = 20.0
    figures: bool = True


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.floating | np.integer):
        return obj.item()
    raise TypeError(f"not JSON serialisable: {type(obj)}")


def _clean(obj: Any) -> Any:
    """Non-finite floats become null so metrics.json is strict JSON."""
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_clean(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def write_timeseries(res: Result, path: Path) -> None:
    """timeseries.parquet: `res.to_pandas()`, each column's unit in the file's metadata
    (key "units", a JSON object column → unit; read with pyarrow's schema.metadata)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from ppcrl.result import unit

    table = pa.Table.from_pandas(res.to_pandas(), preserve_index=False)
    units = {c: unit(c) for c in table.column_names}
    meta = {**(table.schema.metadata or {}), b"units": json.dumps(units).encode()}
    pq.write_table(table.replace_schema_metadata(meta), path)


#: above this many followers the per-UAV metrics go to per_uav.parquet, not metrics.json
PER_UAV_JSON_MAX = 1000


def write_metrics(path: Path, metrics: dict[str, Any]) -> None:
    """metrics.json; for a formation above PER_UAV_JSON_MAX followers the per-UAV entries
    go to per_uav.parquet beside it (metrics.json names it under "per_uav_file")."""
    per = metrics.get("per_uav", [])
    if len(per) > PER_UAV_JSON_MAX:
        import pandas as pd

        pd.DataFrame(per).to_parquet(path.with_name("per_uav.parquet"), index=False)
        metrics = {k: v for k, v in metrics.items() if k != "per_uav"}
        metrics["per_uav_file"] = "per_uav.parquet"
    path.write_text(json.dumps(_clean(metrics), indent=2, default=_json_default) + "\n")


def write_acmi_file(res: Result, path: Path, rate_hz: float, compress: bool) -> Path:
    """Tacview recording of the leader and followers at about rate_hz frames per second."""
    from ppcrl.acmi import AcmiEvent, AcmiObject, roll_from_turn, write_acmi

    keep = np.flatnonzero(res.drawable())
    t_all = res.t
    per_frame = 1.0 / (rate_hz * res.dt * res.log_every)  # samples per frame (may be inf)
    step = max(1, round(min(per_frame, len(keep))))
    idx = keep[::step]
    if idx[-1] != keep[-1]:
        idx = np.append(idx, keep[-1])
    m = res.resolved.count
    lead = np.column_stack([res.leader(c) for c in ("x", "y", "z")])
    pos = np.concatenate(
        [lead[:, None, :], np.stack([res.series(c) for c in ("x", "y", "z")], axis=-1)], axis=1
    )
    psi = np.concatenate([res.leader("psi")[:, None], res.series("psi")], axis=1)
    theta = np.concatenate([res.leader("theta")[:, None], res.series("theta")], axis=1)
    speed = np.concatenate([res.leader("v")[:, None], res.series("v")], axis=1)
    psi_dot = np.gradient(psi[keep], t_all[keep], axis=0) if len(keep) > 1 else 0 * psi[keep]
    roll = np.full_like(psi, np.nan)
    with np.errstate(invalid="ignore"):
        roll[keep] = roll_from_turn(speed[keep], psi_dot)
    flying = np.isfinite(pos[..., 0])
    roll[flying & ~np.isfinite(roll)] = 0.0  # next to a loss the course rate is one-sided
    objects = [
        AcmiObject(name="Virtual leader", color="Red", group="ppcrl", slot=0, callsign="Lead")
    ]
    objects += [
        AcmiObject(name=f"UAV {i + 1}", color="Blue", group="ppcrl", slot=i + 1) for i in range(m)
    ]
    events = []
    conv = res.metrics.get("convergence_time_s")
    if conv is not None and conv <= t_all[idx[-1]]:
        events.append(
            AcmiEvent(
                t=float(conv),
                kind="Bookmark",
                object_index=None,
                text="formation converged (all |ω| ≤ μ∞)",
            )
        )
    ratio = np.max(
        np.abs(np.stack([res.series(f"omega_{a}") / res.series(f"zeta_{a}") for a in "xyz"])),
        axis=0,
    )[keep]
    inside = np.vstack([np.zeros((1, m), dtype=bool), ratio >= 1.0])
    starts = np.argwhere(inside[1:] & ~inside[:-1])
    for j, i in starts[:1000]:
        events.append(
            AcmiEvent(
                t=float(t_all[keep[j]]),
                kind="Message",
                object_index=int(i) + 1,
                text=f"UAV {i + 1} outside its funnel (|ω|/ζ = {ratio[j, i]:.2f})",
            )
        )
    origin = res.scenario.origin
    return write_acmi(
        path,
        t=t_all[idx],
        positions=pos[idx],
        psi=psi[idx],
        theta=theta[idx],
        roll=roll[idx],
        objects=objects,
        origin_lat_deg=origin.latitude_deg,
        origin_lon_deg=origin.longitude_deg,
        origin_alt_m=origin.altitude_m,
        title=f"ppcrl {res.scenario.name} ({res.resolved.kind})",
        events=events,
        compress=compress,
    )


def write_views(res: Result, out: Path) -> None:
    from ppcrl.views3d import plot_trajectories_png, write_trajectories_html

    keep = res.drawable()
    lead = np.column_stack([res.leader(c) for c in ("x", "y", "z")])
    pos = np.concatenate(
        [lead[:, None, :], np.stack([res.series(c) for c in ("x", "y", "z")], axis=-1)], axis=1
    )[keep]
    names = ["virtual", *(f"UAV {i + 1}" for i in range(pos.shape[1] - 1))]
    plot_trajectories_png(
        out / "figures" / "trajectories_3d.png", t=res.t[keep], positions=pos, names=names
    )
    write_trajectories_html(out / "trajectories_3d.html", t=res.t[keep], positions=pos, names=names)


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


def prepare(
    name_or_path: str,
    controller: str | None = None,
    overrides: Overrides = None,
    options: RunOptions | None = None,
    unset: Sequence[str] = (),
) -> tuple[Scenario, Estimate]:
    """Everything `ppcrl run` checks before it starts, writing nothing: the options, the
    scenario (schema, funnel, resolution) and the memory pre-flight. `ppcrl validate` runs
    exactly this, so it says ok when `run` would start."""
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
) -> dict[str, Any]:
    """Load, simulate and write DIR (metrics.json, scenario.toml, time series, figures, ACMI).

    out: the run folder (see `ppcrl.run_folder` for what it may be); None for a fresh
    runs/<scenario>-<controller>-<n>. The metrics returned carry "out", the folder written.

    Raises ScenarioError before anything is written (input, memory, --out); a diverged run
    is still written. Interrupted (an exception, Ctrl-C, SIGTERM through the CLI), it leaves
    nothing of its own behind.
    """
    opts = options or RunOptions()
    scenario, est = prepare(name_or_path, controller, overrides, opts, unset)
    if on_warning is not None:
        on_warning(suspicious(scenario, opts.acmi_rate_hz if opts.acmi else None))
    kind = controller or scenario.controller.kind
    if kind != scenario.controller.kind:  # what ran, so DIR/scenario.toml reruns it
        scenario = with_controller(scenario, kind)
    out = run_folder.default_out(scenario.name, kind) if out is None else Path(out)
    spot = run_folder.reserve(out)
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
            write_metrics(tmp / "metrics.json", res.metrics)
            (tmp / "scenario.toml").write_text(scenario_toml(scenario), encoding="utf-8")
            if res.log is not None and res.finite.any():
                stage("writing the time series")
                write_timeseries(res, tmp / "timeseries.parquet")
                if opts.figures:
                    stage("drawing the figures")
                    res.save_figures(tmp / "figures")
                    stage("drawing the 3-D views")
                    write_views(res, tmp)
                if opts.acmi:
                    stage("writing the Tacview file")
                    name = "flight.zip.acmi" if opts.acmi_zip else "flight.acmi"
                    write_acmi_file(res, tmp / name, opts.acmi_rate_hz, opts.acmi_zip)
        run_folder.put_in_place(spot)
    except BaseException:
        run_folder.discard(spot)
        raise
    if console is not None:
        console.print(summary_table(res))
        console.print(f"wrote {printable(str(out))}", markup=False, highlight=False)
    line, held = verdict(res.metrics, scenario.safety.min_separation_m)
    if console is not None:
        console.print(line, markup=False, highlight=False)
    return {**res.metrics, "out": str(out), "held": held}


def redraw(run_dir: Path) -> list[str]:
    """Redraw figures/ and the 3-D views of a ppcrl run folder from its time series; the
    folder's marker is updated. ScenarioError if it is not a run folder ppcrl wrote."""
    import json as _json

    from ppcrl import atomic
    from ppcrl.run_folder import MARKER, load_run, ours

    run_dir = Path(run_dir)
    if not run_dir.is_dir() or not ours(run_dir):
        raise ScenarioError("run folder", f"{run_dir} is not a ppcrl run folder")
    res = load_run(run_dir)
    if res.log is None or not res.finite.any():
        raise ScenarioError("run folder", f"{run_dir} has no time series to draw")
    paths = res.save_figures(run_dir / "figures")
    write_views(res, run_dir)
    files = sorted(
        p.relative_to(run_dir).as_posix() for p in run_dir.rglob("*") if p.name != MARKER
    )
    atomic.write_text(run_dir / MARKER, _json.dumps({"files": files}, indent=1) + "\n")
    return [*paths, str(run_dir / "figures" / "trajectories_3d.png")]
