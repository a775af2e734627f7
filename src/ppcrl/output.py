"""`ppcrl run`: simulate and write a run directory atomically.

Everything is written into a temporary sibling directory and moved into place at the end,
so invalid input leaves nothing behind and a reader never sees a half-written DIR.
"""

import json
import math
import os
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from rich.console import Console
from rich.table import Table
from rich.text import Text

from ppcrl import atomic
from ppcrl.core.layout import KINDS
from ppcrl.engine import preflight
from ppcrl.engine.preflight import Estimate
from ppcrl.engine.simulate import simulate
from ppcrl.errors import ScenarioError, printable
from ppcrl.result import Result
from ppcrl.scenario import load_scenario, scenario_toml
from ppcrl.scenario.load import Overrides
from ppcrl.scenario.schema import Scenario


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


def summary_table(res: Result) -> Table:
    m = res.metrics
    title = f"{printable(res.scenario.name)} · {res.resolved.kind} · {m['steps']} steps"
    table = Table(title=Text(title, style="italic"))
    for col in (
        "UAV",
        "RMSE (m)",
        "steady RMSE (m)",
        "max |ω|/ζ",
        "violations",
        "converged (s)",
        "energy (m²/s)",
    ):
        table.add_column(col, justify="right")

    def row(name: str, d: dict[str, Any]) -> None:
        conv = d["convergence_time_s"]
        table.add_row(
            name,
            f"{d['rmse']:.4f}",
            f"{d['steady_rmse']:.4f}",
            f"{d['max_funnel_ratio']:.3f}",
            str(d["funnel_violations"]),
            "never" if conv is None else f"{conv:.2f}",
            f"{d['control_energy']:.2f}",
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
) -> tuple[Scenario, Estimate]:
    """Everything `ppcrl run` checks before it starts, writing nothing: the options, the
    scenario (schema, funnel, resolution) and the memory pre-flight. `ppcrl validate` runs
    exactly this, so it says ok when `run` would start."""
    opts = options or RunOptions()
    if controller is not None and controller not in KINDS:
        raise ScenarioError("--controller", f"must be one of {', '.join(KINDS)}")
    if not (math.isfinite(opts.acmi_rate_hz) and opts.acmi_rate_hz > 0):
        raise ScenarioError("--acmi-rate", "must be > 0 and finite")
    scenario = load_scenario(name_or_path, overrides)
    if opts.acmi and opts.acmi_rate_hz * scenario.sim.duration < 1:
        raise ScenarioError(
            "--acmi-rate",
            f"must give at least one frame over the run (≥ {1 / scenario.sim.duration:.3g} "
            f"for {scenario.sim.duration:g} s)",
        )
    return scenario, preflight.check(scenario, outputs=True)


def reserve_out(out: Path) -> tuple[Path, list[Path]]:
    """Check that `out` can be written and create its temporary sibling (and any missing
    parent folders): (temporary dir, folders created). ScenarioError naming --out if not."""
    try:
        return _reserve(Path(out))
    except OSError as err:  # e.g. a name too long to look up
        raise ScenarioError("--out", f"{out} cannot be written ({err.strerror or err})") from None


def _reserve(out: Path) -> tuple[Path, list[Path]]:
    if out.is_symlink() and not out.exists():
        raise ScenarioError("--out", f"{out} is a dangling symbolic link")
    if out.exists() and not out.is_dir():
        raise ScenarioError("--out", f"{out} exists and is not a directory")
    base = out.parent
    missing: list[Path] = []
    while not base.exists():
        if base.is_symlink():
            raise ScenarioError("--out", f"{base} is a dangling symbolic link")
        missing.append(base)
        base = base.parent
    if not base.is_dir():
        raise ScenarioError("--out", f"{base} is not a directory")
    if not os.access(base, os.W_OK | os.X_OK):
        raise ScenarioError("--out", f"{base} is not writable")
    created: list[Path] = []
    try:
        for d in reversed(missing):
            d.mkdir()
            created.append(d)
        tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    except OSError as err:
        _remove_created(created)
        raise ScenarioError("--out", f"{out} cannot be written ({err.strerror or err})") from None
    tmp.chmod(0o755)
    return tmp, created


def _remove_created(created: list[Path]) -> None:
    for d in reversed(created):
        try:
            d.rmdir()
        except OSError:
            break


def run_to_dir(
    name_or_path: str,
    out: Path,
    controller: str | None = None,
    overrides: Overrides = None,
    options: RunOptions | None = None,
    console: Console | None = None,
) -> dict[str, Any]:
    """Load, simulate and write DIR (metrics.json, scenario.toml, time series, figures, ACMI).

    Raises ScenarioError before anything is written (input, memory, --out); a diverged run
    is still written. Interrupted (an exception, Ctrl-C, SIGTERM through the CLI), it leaves
    nothing of its own behind.
    """
    opts = options or RunOptions()
    scenario, est = prepare(name_or_path, controller, overrides, opts)
    out = Path(out)
    tmp, created = reserve_out(out)
    try:
        if console is not None and est.seconds > 30:
            console.print(
                f"estimated: {est.steps * est.uavs:.3g} agent-steps, about "
                f"{est.seconds / 60:.0f} min and {preflight.size(est.bytes)} of memory",
                markup=False,
            )
        res = simulate(scenario, controller)
        write_metrics(tmp / "metrics.json", res.metrics)
        (tmp / "scenario.toml").write_text(scenario_toml(scenario), encoding="utf-8")
        if res.log is not None and res.finite.any():
            res.to_pandas().to_parquet(tmp / "timeseries.parquet", index=False)
            if opts.figures:
                res.plot(str(tmp / "figures"))
                write_views(res, tmp)
            if opts.acmi:
                name = "flight.zip.acmi" if opts.acmi_zip else "flight.acmi"
                write_acmi_file(res, tmp / name, opts.acmi_rate_hz, opts.acmi_zip)
        if out.exists() and atomic.exchange(tmp, out):
            shutil.rmtree(tmp, ignore_errors=True)  # it holds the previous result now
        elif out.exists():  # no atomic exchange here: two renames
            old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old.", dir=out.parent))
            os.replace(out, old / "previous")
            os.replace(tmp, out)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        _remove_created(created)
        raise
    if console is not None:
        console.print(summary_table(res))
        console.print(f"wrote {printable(str(out))}", markup=False, highlight=False)
    return res.metrics
