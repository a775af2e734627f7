"""summary.md, summary.json and figures of a campaign's results.

Per controller and grid setting: the funnel-violation rate (a run violates when any sample
of any follower has |ω_k| ≥ ζ_k on the true error, or the run diverged) with a 95% Wilson
score interval, quantiles of the worst funnel ratio (true and as measured), RMSE, steady
RMSE and minimum separation. Failed runs are counted and left out of every statistic.
"""

import itertools
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ppcrl.campaign.plan import Plan, _label_value
from ppcrl.campaign.store import write_text_atomic

Z95 = 1.959963984540054
QUANTILES = {
    "max_funnel_ratio": (0.05, 0.5, 0.95, 1.0),
    "max_funnel_ratio_measured": (0.5, 0.95),
    "rmse": (0.05, 0.5, 0.95),
    "steady_rmse": (0.5, 0.95),
    "min_separation_m": (0.0, 0.05, 0.5),
}
#: metrics drawn against each varied field
FIGURE_METRICS = ("violation_rate", "max_funnel_ratio", "rmse", "steady_rmse", "min_separation_m")
TITLES = {
    "violation_rate": "funnel-violation rate",
    "max_funnel_ratio": "worst funnel ratio max|ω|/ζ",
    "rmse": "RMSE (m)",
    "steady_rmse": "steady RMSE (m)",
    "min_separation_m": "min separation (m)",
}


def wilson(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """95% Wilson score interval of a proportion k/n ((0, 1) when n = 0)."""
    if n == 0:
        return 0.0, 1.0
    p = k / n
    den = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1.0 - p) / n + z * z / (4 * n * n)) / den
    lo = 0.0 if k == 0 else max(0.0, centre - half)
    hi = 1.0 if k == n else min(1.0, centre + half)
    return lo, hi


def _clean(x: Any) -> Any:
    if isinstance(x, float | np.floating):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_clean(v) for v in x]
    return x


def _qname(q: float) -> str:
    return {0.0: "min", 1.0: "max"}.get(q, f"q{round(q * 100):02d}")


def violated(df: pd.DataFrame) -> pd.Series:
    return (df["funnel_violations"].fillna(0) > 0) | df["diverged"].fillna(False).astype(bool)


def group_stats(df: pd.DataFrame) -> dict[str, Any]:
    """Statistics of the rows of one group (any mix of ok and failed runs)."""
    ok = df[df["status"] == "ok"]
    n = len(ok)
    k = int(violated(ok).sum())
    lo, hi = wilson(k, n)
    out: dict[str, Any] = {
        "runs": len(df),
        "ok": n,
        "rejected": int((df["status"] == "rejected").sum()),
        "failed": int((~df["status"].isin(["ok", "rejected"])).sum()),
        "diverged": int(ok["diverged"].fillna(False).astype(bool).sum()),
        "violation": {"count": k, "rate": k / n if n else None, "ci95": [lo, hi]},
    }
    for metric, qs in QUANTILES.items():
        col = pd.to_numeric(ok[metric], errors="coerce").replace([np.inf, -np.inf], np.nan)
        col = col.dropna()
        out[metric] = {_qname(q): (float(col.quantile(q)) if len(col) else None) for q in qs}
        out[metric]["mean"] = float(col.mean()) if len(col) else None
    return out


def _fmt(x: Any, digits: int = 3) -> str:
    if x is None:
        return "–"
    return f"{x:.{digits}g}"


def _pct(x: float | None) -> str:
    return "–" if x is None else f"{100 * x:.1f}%"


def compute(plan: Plan, df: pd.DataFrame) -> dict[str, Any]:
    spec = plan.spec
    groups = []
    for s in plan.settings:
        for kind in spec.controllers:
            sub = df[(df["setting"] == s.index) & (df["controller"] == kind)]
            groups.append(
                {
                    "setting": s.index,
                    "label": s.label,
                    "values": s.values,
                    "controller": kind,
                    **group_stats(sub),
                }
            )
    overall = [
        {"controller": kind, **group_stats(df[df["controller"] == kind])}
        for kind in spec.controllers
    ]
    failed = df[~df["status"].isin(["ok", "rejected"])]
    rejected = df[df["status"] == "rejected"]
    return {
        "campaign": spec.name,
        "description": spec.description,
        "scenario": spec.scenario,
        "digest": plan.digest,
        "design": spec.design,
        "seed": spec.seed,
        "runs_per_controller": spec.runs,
        "controllers": list(spec.controllers),
        "rows": len(df),
        "varied": [
            {
                "field": v.field,
                "label": v.name,
                **(
                    {"values": v.values}
                    if v.values is not None
                    else {"distribution": v.distribution}
                ),
            }
            for v in spec.vary
        ],
        "settings": [
            {"index": s.index, "label": s.label, "values": s.values} for s in plan.settings
        ],
        "groups": groups,
        "overall": overall,
        "failed_runs": [
            {"run": int(r.run), "controller": r.controller, "error": r.error}
            for r in failed.head(50).itertuples()
        ],
        "failed_total": len(failed),
        "rejected_runs": [
            {"run": int(r.run), "controller": r.controller, "error": r.error}
            for r in rejected.head(10).itertuples()
        ],
        "rejected_total": len(rejected),
    }


def _row(g: dict[str, Any], first: str) -> str:
    v = g["violation"]
    r, m, rm, st, sep = (
        g["max_funnel_ratio"],
        g["max_funnel_ratio_measured"],
        g["rmse"],
        g["steady_rmse"],
        g["min_separation_m"],
    )
    ci = f"[{_pct(v['ci95'][0])}, {_pct(v['ci95'][1])}]"
    return (
        f"| {first} | {g['controller']} | {g['ok']} | {_pct(v['rate'])} {ci} | "
        f"{_fmt(r['q50'])} / {_fmt(r['q95'])} / {_fmt(r['max'])} | "
        f"{_fmt(m['q50'])} / {_fmt(m['q95'])} | "
        f"{_fmt(rm['q50'])} / {_fmt(rm['q95'])} | {_fmt(st['q50'])} / {_fmt(st['q95'])} | "
        f"{_fmt(sep['min'])} / {_fmt(sep['q05'])} | {g.get('rejected', 0)} | {g['failed']} |"
    )


HEADER = (
    "| {first} | controller | runs | violation rate [95% CI] | worst ratio q50 / q95 / "
    "max | measured ratio q50 / q95 | RMSE (m) q50 / q95 | steady RMSE (m) q50 / q95 | "
    "min sep. (m) min / q05 | rejected | failed |\n|---|---|--:|---|---|---|---|---|---|--:|--:|"
)


def markdown(summary: dict[str, Any], figures: list[str], timing: dict[str, Any]) -> str:
    lines = [f"# Campaign `{summary['campaign']}`", ""]
    if not summary.get("complete", True):
        lines += [
            f"**incomplete: {summary['chunks_finished']} of {summary['chunks']} chunks** "
            f"({summary['rows']} of {summary['runs_per_controller'] * len(summary['controllers'])}"
            " simulations); the tables below cover only the finished chunks. Rerun with "
            "`--resume` to finish it.",
            "",
        ]
    if summary["description"]:
        lines += [summary["description"], ""]
    lines += [
        f"- base scenario: `{summary['scenario']}`; design: {summary['design']}; "
        f"seed: {summary['seed']}",
        f"- {summary['runs_per_controller']} runs per controller × "
        f"{len(summary['controllers'])} controllers ({', '.join(summary['controllers'])}) "
        f"= {summary['rows']} simulations; {len(summary['settings'])} grid settings",
        "- varied: "
        + "; ".join(
            f"`{v['field']}` "
            + (f"∈ {_label_value(v['values'])}" if "values" in v else f"~ {v['distribution']}")
            for v in summary["varied"]
        )
        if summary["varied"]
        else "- varied: nothing",
        f"- failed runs: {summary['failed_total']}",
        f"- rejected before running (the scenario check: a funnel the limits cannot meet, "
        f"a start outside it): {summary.get('rejected_total', 0)}; never run, never counted "
        "as held",
        f"- spec digest: `{summary['digest'][:16]}`",
    ]
    if timing:
        lines.append(
            f"- wall time: {timing.get('elapsed_s', 0):.1f} s "
            f"({timing.get('workers', '?')} workers)"
        )
    lines += [
        "",
        "A run violates the funnel when any follower's *true* error leaves it "
        "(|ω_k| ≥ ζ_k) at any sample, or the run diverges. Intervals are 95% Wilson "
        "score intervals; quantiles are over runs.",
        "",
        "## Per controller",
        "",
        HEADER.format(first="all settings"),
    ]
    lines += [_row(g, "all") for g in summary["overall"]]
    lines += ["", "## Per setting and controller", "", HEADER.format(first="setting")]
    lines += [_row(g, g["label"]) for g in summary["groups"]]
    if summary["failed_runs"]:
        lines += [
            "",
            "## Failed runs (first 50)",
            "",
            "| run | controller | error |",
            "|--:|---|---|",
        ]
        lines += [
            f"| {f['run']} | {f['controller']} | {f['error']} |" for f in summary["failed_runs"]
        ]
    if summary.get("rejected_runs"):
        lines += [
            "",
            "## Rejected runs (first 10)",
            "",
            "| run | controller | why |",
            "|--:|---|---|",
        ]
        lines += [
            f"| {f['run']} | {f['controller']} | {f['error']} |" for f in summary["rejected_runs"]
        ]
    if figures:
        lines += ["", "## Figures", ""]
        lines += [f"- [`{f}`]({f})" for f in figures]
    return "\n".join(lines) + "\n"


def _canon(x: Any) -> Any:
    """A hashable, type-normalised form of a varied value (Parquet floats lists, JSON text)."""
    if hasattr(x, "tolist"):
        x = x.tolist()
    if isinstance(x, list | tuple):
        return tuple(_canon(e) for e in x)
    if isinstance(x, int | float) and not isinstance(x, bool):
        return float(x)
    if isinstance(x, str):
        try:
            parsed = json.loads(x)
        except ValueError:
            return x
        return _canon(parsed) if not isinstance(parsed, str) else x
    return x


def _series(plan: Plan, df: pd.DataFrame, field: str) -> tuple[list[str], list[pd.DataFrame], bool]:
    """x labels and the row subsets along one varied field; whether x is numeric."""
    v = next(x for x in plan.spec.vary if x.field == field)
    if v.values is not None or v.distribution == "choice":
        vals = v.values if v.values is not None else (v.choices or [])
        sub = df
        if v.values is not None and plan.baseline:  # one-at-a-time: others at baseline
            keep = [
                s.index
                for s in plan.settings
                if all(s.values[f] == b for f, b in plan.baseline.items() if f != field)
            ]
            sub = df[df["setting"].isin(keep)]
        col = sub[field].map(_canon)
        parts = [sub[col == _canon(x)] for x in vals]
        numeric = all(isinstance(x, int | float) and not isinstance(x, bool) for x in vals)
        return [_label_value(x) for x in vals], parts, numeric
    x = pd.to_numeric(df[field], errors="coerce")
    edges: list[float] = (
        list(np.unique(np.quantile(x.dropna(), np.linspace(0, 1, 9)))) if x.notna().any() else []
    )
    labels, parts = [], []
    for a, b in itertools.pairwise(edges):
        m = (x >= a) & ((x < b) | (b == edges[-1]))
        parts.append(df[m])
        labels.append(f"{float(x[m].median()):.3g}")
    return labels, parts, True


def figures(plan: Plan, df: pd.DataFrame, out: Path) -> list[str]:
    """One PNG per varied field: each metric against the field, one line per controller."""
    from matplotlib.figure import Figure

    paths = []
    (out / "figures").mkdir(parents=True, exist_ok=True)
    for v in plan.spec.vary:
        labels, parts, numeric = _series(plan, df, v.field)
        if not labels:
            continue
        # a fixed layout: the constrained layout engine took ≈ 0.4 s per figure
        fig = Figure(figsize=(13.0, 7.5))
        fig.subplots_adjust(left=0.06, right=0.98, bottom=0.08, top=0.9, wspace=0.3, hspace=0.4)
        grid = fig.subplots(2, 3)
        axes = list(grid.flat[: len(FIGURE_METRICS)])
        legend_ax = grid.flat[-1]
        xs = [float(s) for s in labels] if numeric else list(range(len(labels)))
        for ax, metric in zip(axes, FIGURE_METRICS, strict=True):
            for kind in plan.spec.controllers:
                mid, lo, hi = [], [], []
                for part in parts:
                    ok = part[(part["controller"] == kind) & (part["status"] == "ok")]
                    if metric == "violation_rate":
                        n, k = len(ok), int(violated(ok).sum())
                        a, b = wilson(k, n)
                        mid.append(k / n if n else np.nan)
                        lo.append(a)
                        hi.append(b)
                    else:
                        col = pd.to_numeric(ok[metric], errors="coerce").dropna()
                        q = col.quantile([0.05, 0.5, 0.95]) if len(col) else None
                        mid.append(float(q[0.5]) if q is not None else np.nan)
                        lo.append(float(q[0.05]) if q is not None else np.nan)
                        hi.append(float(q[0.95]) if q is not None else np.nan)
                line = ax.plot(xs, mid, marker="o", label=kind)[0]
                ax.fill_between(xs, lo, hi, color=line.get_color(), alpha=0.15, linewidth=0)
            ax.set_title(TITLES[metric], fontsize=9)
            ax.set_xlabel(v.name, fontsize=8)
            if not numeric:
                ax.set_xticks(xs, labels, rotation=20, fontsize=7)
            if metric == "max_funnel_ratio":
                ax.axhline(1.0, color="k", linewidth=0.6, linestyle="--")
            if metric != "violation_rate":
                vals = [y for line in ax.get_lines() for y in line.get_ydata() if y == y]
                if vals and min(vals) > 0 and max(vals) / min(vals) > 50:
                    ax.set_yscale("log")
            ax.grid(alpha=0.3)
        handles, names = axes[0].get_legend_handles_labels()
        legend_ax.axis("off")
        legend_ax.legend(handles, names, loc="center", fontsize=10, title="controller")
        fig.suptitle(
            f"{plan.spec.name}: metrics vs {v.name} (median and 5–95% band; "
            "violation rate with its Wilson 95% interval)",
            fontsize=10,
        )
        name = f"figures/{v.field}.png"
        fig.savefig(out / name, dpi=110)
        paths.append(name)
    return paths


def write_summary(
    plan: Plan, df: pd.DataFrame, out: Path, timing: dict[str, Any] | None = None
) -> dict[str, Any]:
    """Write DIR/summary.json, DIR/summary.md and DIR/figures/*.png; return the summary."""
    summary = compute(plan, df)
    figs = figures(plan, df, out)
    summary["figures"] = figs
    summary["timing"] = timing or {}
    finished = (timing or {}).get("chunks_finished", plan.spec.chunks)
    summary["complete"] = finished == plan.spec.chunks
    summary["chunks_finished"] = finished
    summary["chunks"] = plan.spec.chunks
    write_text_atomic(
        out / "summary.json", json.dumps(_clean(summary), indent=2, allow_nan=False) + "\n"
    )
    write_text_atomic(out / "summary.md", markdown(summary, figs, timing or {}))
    return summary
