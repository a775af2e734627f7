"""Run a campaign on Dask, chunk by chunk, resumable.

Chunks are submitted to an in-process ``LocalCluster`` (worker threads in this process, one
per worker: the compiled engine releases the GIL, and ppcrl and its compiled variants are
loaded once instead of once per worker process — ≈ 1 s less of a campaign's time here) or
to an existing scheduler (``--scheduler ADDRESS``; its workers need ppcrl installed).
Workers return rows; this process writes each finished chunk atomically, so a campaign
killed at any moment and resumed with ``resume=True`` redoes no finished chunk, loses
none and ends with the same results as an uninterrupted one.
"""

import logging
import os
import platform
import time
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    ProgressColumn,
    Task,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)
from rich.text import Text

from ppcrl.campaign import store
from ppcrl.campaign.plan import Plan, prepare
from ppcrl.campaign.spec import parse_spec, read_spec_text
from ppcrl.campaign.worker import rows_table, run_chunk
from ppcrl.errors import ScenarioError

CONNECT_TIMEOUT = "10s"


class RateColumn(ProgressColumn):
    """Simulations per second over rich's recent window."""

    def render(self, task: Task) -> Text:
        speed = task.speed
        return Text("– runs/s" if speed is None else f"{speed:.1f} runs/s", style="cyan")


def load_plan(spec: str | Path) -> Plan:
    """Read, validate and prepare a campaign spec (built-in name or TOML file)."""
    text, where, spec_dir = read_spec_text(spec)
    return prepare(parse_spec(text, where), spec_dir)


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} logical CPUs, {platform.system()} {platform.release()}"


def _client(scheduler: str | None, workers: int | None):
    try:
        from distributed import Client, LocalCluster
    except ImportError:  # pragma: no cover - the campaign extra is not installed
        raise ScenarioError(
            "campaign", "needs dask[distributed]: pip install 'ppcrl[campaign]'"
        ) from None
    if scheduler is not None:
        try:
            return Client(scheduler, timeout=CONNECT_TIMEOUT), None
        except (OSError, TimeoutError) as err:
            raise ScenarioError("--scheduler", f"cannot reach {scheduler} ({err})") from None
    n = workers or os.cpu_count() or 1
    cluster = LocalCluster(
        n_workers=n,
        threads_per_worker=1,
        processes=False,
        dashboard_address=None,
        silence_logs=logging.ERROR,
    )
    return Client(cluster), cluster


def _execute(
    plan: Plan, out: Path, todo: list[int], expected: dict[int, int], client: Any, console: Console
) -> list[str]:
    """Submit the chunks, write each as it finishes; the errors of chunks that did not."""
    from distributed import as_completed

    errors: list[str] = []
    columns = [
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("runs"),
        RateColumn(),
        TimeElapsedColumn(),
        TextColumn("left"),
        TimeRemainingColumn(),
    ]
    already = sum(n for c, n in expected.items() if c not in set(todo))
    with Progress(*columns, console=console) as progress:
        task = progress.add_task(plan.spec.name, total=plan.total, completed=already)
        key = f"ppcrl-{plan.digest[:12]}"
        futures = {
            client.submit(_chunk_task, plan, c, pure=False, key=f"{key}-{c}"): c for c in todo
        }
        for fut in as_completed(futures):
            c = futures[fut]
            try:
                rows = fut.result()
            except Exception as err:  # the task itself failed (e.g. its worker died)
                errors.append(f"chunk {c}: {type(err).__name__}: {err}")
                progress.advance(task, expected[c])
                continue
            store.write_table_atomic(store.chunk_path(out, c), rows_table(plan, rows))
            progress.advance(task, len(rows))
    return errors


def _chunk_task(plan: Plan, chunk: int) -> list[dict[str, Any]]:
    return run_chunk(plan, chunk)


def run_campaign(
    spec: str | Path,
    out: Path,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    resume: bool = False,
    console: Console | None = None,
) -> dict[str, Any]:
    """Run (or resume) a campaign into DIR; return its summary dict.

    DIR/chunks/chunk-NNNNNN.parquet: one row per (run, controller) of each finished chunk;
    DIR/results.parquet: all of them in run order; DIR/summary.md, DIR/summary.json and
    DIR/figures/*.png. Raises ScenarioError (one line) on a bad spec or directory.
    """
    console = console or Console()
    out = Path(out)
    plan = load_plan(spec)
    s = plan.spec
    manifest = {
        "digest": plan.digest,
        "name": s.name,
        "runs": s.runs,
        "controllers": list(s.controllers),
        "chunk_size": s.chunk_size,
        "chunks": s.chunks,
        "spec": s.model_dump(mode="json", by_alias=True),
        "base_scenario": plan.base,
    }
    client, cluster = (None, None) if scheduler is None else _client(scheduler, workers)
    try:  # an unreachable scheduler fails above, before DIR is touched
        store.open_directory(out, manifest, resume)
        expected = {c: plan.chunk_rows(c) for c in range(s.chunks)}
        done = store.finished_chunks(out, expected)
        todo = [c for c in range(s.chunks) if c not in done]
        if done:
            console.print(f"resuming: {len(done)} of {s.chunks} chunks already finished")
        t0 = time.perf_counter()
        errors: list[str] = []
        n_workers = 0
        if todo:
            if client is None:
                client, cluster = _client(None, workers)
            n_workers = len(client.scheduler_info().get("workers", {}))
            errors = _execute(plan, out, todo, expected, client, console)
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    elapsed = time.perf_counter() - t0
    table = store.combine(out, s.chunks)
    df = table.to_pandas()
    from ppcrl.campaign.summary import write_summary

    timing = {
        "elapsed_s": elapsed,
        "workers": n_workers or workers or os.cpu_count(),
        "chunks_run": len(todo),
        "chunks_resumed": len(done),
        "machine": machine(),
    }
    summary = write_summary(plan, df, out, timing)
    bad = int((df["status"] != "ok").sum()) if len(df) else 0
    console.print(f"{len(df)} runs in {elapsed:.1f} s ({bad} failed) → {out}/summary.md")
    for e in errors:
        console.print(f"[red]not finished[/red] {e}; rerun with --resume", markup=True)
    return summary
