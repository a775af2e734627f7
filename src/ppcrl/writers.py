"""The files of a run folder, each written from a Result: metrics.json (and per_uav.parquet
for large formations), timeseries.parquet with units, the Tacview recording and the 3-D
views. `ppcrl.output.run_to_dir` calls them into the run's temporary folder.
"""

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from ppcrl.result import Result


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
    """timeseries.parquet: `res.columns()` (the table `res.to_pandas()` holds), each
    column's unit in the file's metadata (key "units", a JSON object column → unit; read
    with pyarrow's schema.metadata)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from ppcrl.result import unit

    cols = res.columns()
    table = pa.Table.from_arrays([_arrow(v) for v in cols.values()], names=list(cols))
    units = {c: unit(c) for c in table.column_names}
    pq.write_table(table.replace_schema_metadata({b"units": json.dumps(units).encode()}), path)


def _arrow(values: np.ndarray) -> Any:
    """A float64 or int64 column as an Arrow array over the same memory, NaN as null (an
    absent UAV's values are missing, as pandas writes them). Built from buffers: pyarrow's
    array constructors import pandas (0.7 s) to ask whether the input is a Series."""
    import pyarrow as pa

    a = np.ascontiguousarray(values)
    kind = {"f": pa.float64(), "i": pa.int64()}[a.dtype.kind]
    a = a.astype(np.float64 if a.dtype.kind == "f" else np.int64, copy=False)
    missing = np.isnan(a) if a.dtype.kind == "f" else np.zeros(a.size, dtype=bool)
    valid = None
    nulls = int(missing.sum())
    if nulls:
        valid = pa.py_buffer(np.packbits(~missing, bitorder="little"))
    return pa.Array.from_buffers(kind, a.size, [valid, pa.py_buffer(a)], null_count=nulls)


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
    if "roll" in res.plant_log:  # a 6-DOF plant: the aircraft's own attitude
        for name, arr in (("roll", roll), ("pitch", theta), ("heading", psi)):
            arr[:, 1:] = res.plant_log[name]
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
    """figures/trajectories_3d.png and trajectories_3d.html (with each follower's funnel
    around its slot, the slot being the position less the true error ω)."""
    from ppcrl.viewer import write_trajectories_html
    from ppcrl.views3d import plot_trajectories_png

    keep = res.drawable()
    lead = np.column_stack([res.leader(c) for c in ("x", "y", "z")])
    own = np.stack([res.series(c) for c in ("x", "y", "z")], axis=-1)
    omega = np.stack([res.series(f"omega_{c}") for c in ("x", "y", "z")], axis=-1)
    zeta = np.stack([res.series(f"zeta_{c}") for c in ("x", "y", "z")], axis=-1)
    none = np.full_like(lead[:, None, :], np.nan)
    pos = np.concatenate([lead[:, None, :], own], axis=1)[keep]
    refs = np.concatenate([none, own - omega], axis=1)[keep]
    funnels = np.concatenate([none, zeta], axis=1)[keep]
    names = ["virtual", *(f"UAV {i + 1}" for i in range(pos.shape[1] - 1))]
    t = res.t[keep]
    plot_trajectories_png(out / "figures" / "trajectories_3d.png", t=t, positions=pos, names=names)
    write_trajectories_html(
        out / "trajectories_3d.html",
        t=t,
        positions=pos,
        names=names,
        references=refs,
        funnels=funnels,
    )
