"""Run one chunk: build each run's scenario, batch them through the engine, one row per run.

A run whose scenario does not validate or resolve, or whose simulation raises, becomes a
row with ``status = "failed"`` and its error text (``"rejected"`` when the scenario check
refuses it before it runs: a funnel the limits cannot meet, a start outside the funnel);
the rest of the chunk goes on. When a
batch call raises, its runs are retried one by one so only the culprit fails.
"""

import json
from typing import Any

import pyarrow as pa

from ppcrl.campaign.plan import Plan
from ppcrl.errors import ScenarioError
from ppcrl.scenario.load import validate

#: top-level scalar metrics stored as columns (wall_time_s is left out: not reproducible)
FLOAT_METRICS = (
    "mse",
    "rmse",
    "mae",
    "steady_mse",
    "steady_rmse",
    "steady_mae",
    "max_funnel_ratio",
    "max_funnel_ratio_measured",
    "control_energy",
    "cost_integral",
    "convergence_time_s",
    "min_separation_m",
    "funnel_rho",
    "safety_active_s",
    "diverged_time_s",
)
INT_METRICS = ("funnel_violations", "steps")
BOOL_METRICS = ("diverged",)
CANDIDATE_PARTS = ("whole", "steady")
CANDIDATE_KEYS = (
    "mse",
    "rmse",
    "mae",
    "mse_e",
    "rmse_e",
    "mae_e",
    "mse_norm",
    "rmse_norm",
    "mae_norm",
)
SKIPPED_METRICS = ("wall_time_s",)
FIXED = ("run", "controller", "setting", "seed", "status", "error")


def _error_text(err: BaseException) -> str:
    text = " ".join(str(err).split())
    name = type(err).__name__
    return f"{name}: {text}" if text else name


def _value_type(values: list[Any]) -> pa.DataType:
    vals = [v for v in values if v is not None]
    if vals and all(isinstance(v, bool) for v in vals):
        return pa.bool_()
    if vals and all(isinstance(v, int) and not isinstance(v, bool) for v in vals):
        return pa.int64()
    if vals and all(isinstance(v, int | float) and not isinstance(v, bool) for v in vals):
        return pa.float64()
    if vals and all(isinstance(v, str) for v in vals):
        return pa.string()
    if vals and all(
        isinstance(v, list)
        and all(isinstance(x, int | float) and not isinstance(x, bool) for x in v)
        for v in vals
    ):
        return pa.list_(pa.float64())
    return pa.string()  # anything else: its JSON text


def value_types(plan: Plan) -> dict[str, pa.DataType]:
    out = {}
    for v in plan.spec.vary:
        if v.values is not None:
            out[v.field] = _value_type(list(v.values))
        elif v.distribution == "choice":
            out[v.field] = _value_type(list(v.choices or []))
        elif v.distribution == "integers":
            out[v.field] = pa.int64()
        else:
            out[v.field] = pa.float64()
    return out


def schema(plan: Plan) -> pa.Schema:
    """The Parquet schema of a chunk: identical for every chunk of a campaign."""
    fields = [
        pa.field("run", pa.int64()),
        pa.field("controller", pa.string()),
        pa.field("setting", pa.int64()),
        pa.field("seed", pa.int64()),
        pa.field("status", pa.string()),
        pa.field("error", pa.string()),
    ]
    fields += [pa.field(name, t) for name, t in value_types(plan).items()]
    fields += [pa.field(m, pa.float64()) for m in FLOAT_METRICS]
    fields += [pa.field(m, pa.int64()) for m in INT_METRICS]
    fields += [pa.field(m, pa.bool_()) for m in BOOL_METRICS]
    fields += [pa.field("lost_uavs", pa.list_(pa.int64()))]
    fields += [
        pa.field(f"candidates.{p}.{k}", pa.float64())
        for p in CANDIDATE_PARTS
        for k in CANDIDATE_KEYS
    ]
    fields += [pa.field("per_uav", pa.string())]
    # the kind mpc's solves and fallbacks (null for the other kinds); its compute times
    # vary from run to run, so they stay out of a campaign's rows
    fields += [pa.field("mpc_solves", pa.int64()), pa.field("mpc_fallbacks", pa.int64())]
    return pa.schema(fields)


def _store_value(value: Any, t: pa.DataType) -> Any:
    if t == pa.string() and not isinstance(value, str):
        return json.dumps(value)
    if t == pa.float64() and value is not None:
        return float(value)
    if t == pa.list_(pa.float64()):
        return [float(x) for x in value]
    return value


def _num(x: Any) -> Any:
    return None if x is None else float(x)


def metric_columns(metrics: dict[str, Any]) -> dict[str, Any]:
    """The metric columns of one row from a metrics dict."""
    row: dict[str, Any] = {m: _num(metrics.get(m)) for m in FLOAT_METRICS}
    row.update({m: int(metrics[m]) for m in INT_METRICS})
    row.update({m: bool(metrics[m]) for m in BOOL_METRICS})
    row["lost_uavs"] = [int(i) for i in metrics["lost_uavs"]]
    cand = metrics.get("candidates", {})
    for p in CANDIDATE_PARTS:
        for k in CANDIDATE_KEYS:
            row[f"candidates.{p}.{k}"] = _num(cand.get(p, {}).get(k))
    row["per_uav"] = json.dumps(metrics.get("per_uav", []), allow_nan=True)
    mpc = metrics.get("mpc")
    row["mpc_solves"] = None if mpc is None else int(mpc["solves"])
    row["mpc_fallbacks"] = None if mpc is None else int(mpc["fallbacks"])
    return row


def _simulate(resolved: list[Any]) -> list[Any]:
    from ppcrl.engine.simulate import simulate_runs

    return simulate_runs(resolved, log_every=0, parallel=False)


def run_chunk(plan: Plan, chunk: int) -> list[dict[str, Any]]:
    """Rows of one chunk, run-major then controller in spec order (never raises per run)."""
    from ppcrl.engine.setup import resolve

    types = value_types(plan)
    rows: list[dict[str, Any]] = []
    pending: list[tuple[int, Any]] = []  # (row index, Resolved)
    for j in plan.chunk_runs(chunk):
        base_row: dict[str, Any] = {"run": j, "status": "ok", "error": None}
        scenario = None
        err: BaseException | None = None
        try:
            setting, seed, values, raw = plan.scenario_raw(j)
            base_row.update(setting=setting, seed=seed)
            base_row.update({f: _store_value(values[f], types[f]) for f in types})
            scenario = validate(raw)
        except Exception as exc:  # a bad draw: every controller's row of this run fails
            err = exc
        for kind in plan.spec.controllers:
            row = {**base_row, "controller": kind}
            rows.append(row)
            if scenario is None:
                row.update(status="failed", error=_error_text(err) if err else "invalid")
                continue
            try:
                pending.append((len(rows) - 1, resolve(scenario, kind)))
            except ScenarioError as exc:  # the scenario check: never run, never held
                row.update(status="rejected", error=_error_text(exc))
            except Exception as exc:
                row.update(status="failed", error=_error_text(exc))
    # one call: simulate_runs batches the runs that can share a batch (`structure_key`)
    for items in [pending] if pending else []:
        try:
            results = _simulate([r for _, r in items])
            done = list(zip(items, results, strict=True))
        except Exception:
            done = []
            for item in items:
                try:
                    done.append((item, _simulate([item[1]])[0]))
                except Exception as exc:
                    rows[item[0]].update(status="failed", error=_error_text(exc))
        for (idx, _), res in done:
            rows[idx].update(metric_columns(res.metrics))
    return rows


def rows_table(plan: Plan, rows: list[dict[str, Any]]) -> pa.Table:
    """A chunk's rows as an Arrow table with the campaign schema (missing values null)."""
    sch = schema(plan)
    cols = {name: [row.get(name) for row in rows] for name in sch.names}
    return pa.table(cols, schema=sch)
