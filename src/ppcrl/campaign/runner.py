"""Run a campaign on Dask, chunk by chunk, resumable.

Locally, chunks run on a pool of worker threads in this process (the compiled engine
releases the GIL; ppcrl and its compiled variants load once; no socket is opened and no
scratch folder made). ``--scheduler ADDRESS`` sends them to a running Dask scheduler
instead (its workers need ppcrl installed). Dask moves tasks and results with pickle, so a
scheduler must be trusted: on a shared network give it TLS (``tls``, Dask's ``Security``).
Workers return rows; this process writes each finished chunk atomically, so a campaign
killed at any moment and resumed with ``resume=True`` redoes no finished chunk, loses
none and ends with the same results as an uninterrupted one. A campaign that ends with a
chunk unfinished raises CampaignIncomplete after writing its (incomplete) summary.
"""

import os
import platform
import time
from concurrent.futures import ThreadPoolExecutor
from concurrent.futures import as_completed as threads_completed
from pathlib import Path
from typing import Any, NamedTuple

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
from ppcrl.campaign.worker import rows_table, run_chunk, schema
from ppcrl.errors import CampaignIncomplete, ScenarioError, printable

CONNECT_TIMEOUT = "10s"
SCHEMES = ("tcp", "tls", "inproc", "ucx", "ws", "wss")


class Tls(NamedTuple):
    """Files for a TLS connection to a Dask scheduler (distributed.security.Security)."""

    ca_file: Path | None
    cert: Path | None
    key: Path | None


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


def check_workers(workers: int | None) -> int:
    """Local worker threads: 1 ≤ n ≤ this machine's CPUs (default: all of them)."""
    cpus = os.cpu_count() or 1
    if workers is None:
        return cpus
    if not 1 <= workers <= cpus:
        raise ScenarioError("--workers", f"must be between 1 and {cpus} (this machine's CPUs)")
    return workers


def check_scheduler(address: str) -> None:
    """A scheduler address: scheme://host:port with a scheme Dask speaks, or host:port."""
    scheme, sep, rest = address.partition("://")
    if not sep:
        scheme, rest = "tcp", address
    host, colon, port = rest.rpartition(":")
    if scheme == "inproc":
        return
    if scheme not in SCHEMES or not colon or not host or not port.isdigit():
        raise ScenarioError(
            "--scheduler", f"must look like tcp://HOST:PORT or tls://HOST:PORT, not {address!r}"
        )


def _client(scheduler: str, tls: Tls | None) -> Any:
    try:
        from distributed import Client
        from distributed.security import Security
    except ImportError:  # pragma: no cover - the campaign extra is not installed
        raise ScenarioError(
            "campaign", "needs dask[distributed]: pip install 'ppcrl[campaign]'"
        ) from None
    check_scheduler(scheduler)
    security = None
    if tls is not None:
        for name, path in (("--tls-ca", tls.ca_file), ("--tls-cert", tls.cert)):
            if path is None or not Path(path).is_file():
                raise ScenarioError(name, "must name an existing file (TLS needs both)")
        if tls.key is not None and not Path(tls.key).is_file():
            raise ScenarioError("--tls-key", "must name an existing file")
        security = Security(
            tls_ca_file=str(tls.ca_file),
            tls_client_cert=str(tls.cert),
            tls_client_key=None if tls.key is None else str(tls.key),
            require_encryption=True,
        )
    try:
        return Client(scheduler, timeout=CONNECT_TIMEOUT, security=security)
    except (OSError, TimeoutError, ValueError) as err:
        raise ScenarioError("--scheduler", f"cannot reach {scheduler} ({err})") from None


def _execute(
    plan: Plan,
    out: Path,
    todo: list[int],
    expected: dict[int, int],
    client: Any,
    console: Console,
) -> dict[int, str]:
    """Submit the chunks, write each as it finishes; {chunk: error} of those that did not.

    client: a ThreadPoolExecutor (local) or a distributed Client. A finished chunk's future
    is dropped once its file is written, so the cluster releases its rows."""
    errors: dict[int, str] = {}
    columns = [
        TextColumn("{task.description}", markup=False, style="bold"),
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
        task = progress.add_task(printable(plan.spec.name), total=plan.total, completed=already)
        if isinstance(client, ThreadPoolExecutor):
            futures = {client.submit(_chunk_task, plan, c): c for c in todo}
            finished = threads_completed(list(futures))
        else:
            from distributed import as_completed

            key = f"ppcrl-{plan.digest[:12]}"
            futures = {
                client.submit(_chunk_task, plan, c, pure=False, key=f"{key}-{c}"): c for c in todo
            }
            finished = as_completed(list(futures))
        for fut in finished:
            c = futures.pop(fut)
            try:
                rows = fut.result()
            except Exception as err:  # the task itself failed (e.g. its worker died)
                errors[c] = f"{type(err).__name__}: {err}"
                progress.advance(task, expected[c])
                continue
            store.write_chunk(out, plan, c, rows_table(plan, rows))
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
    tls: Tls | None = None,
) -> dict[str, Any]:
    """Run (or resume) a campaign into DIR; return its summary dict.

    DIR/chunks/chunk-NNNNNN.parquet: one row per (run, controller) of each finished chunk;
    DIR/results.parquet: all of them in run order; DIR/summary.md, DIR/summary.json and
    DIR/figures/*.png. Raises ScenarioError (one line) on a bad spec, option or directory,
    before anything is written; CampaignIncomplete when a chunk did not finish.
    """
    console = console or Console(highlight=False)
    out = Path(out)
    plan = load_plan(spec)
    n_local = check_workers(workers) if scheduler is None else 0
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
    client = None if scheduler is None else _client(scheduler, tls)
    try:  # an unreachable scheduler fails above, before DIR is touched
        store.open_directory(out, manifest, resume)
        expected = {c: plan.chunk_rows(c) for c in range(s.chunks)}
        done, redo = store.finished_chunks(out, plan, expected)
        for c, why in sorted(redo.items()):
            console.print(f"chunk {c}: {why}; running it again", markup=False)
        todo = [c for c in range(s.chunks) if c not in done]
        if done:
            console.print(f"resuming: {len(done)} of {s.chunks} chunks already finished")
        t0 = time.perf_counter()
        errors: dict[int, str] = {}
        n_workers = n_local
        if todo:
            if client is None:
                client = ThreadPoolExecutor(max_workers=n_local, thread_name_prefix="ppcrl")
            else:
                n_workers = len(client.scheduler_info().get("workers", {}))
            errors = _execute(plan, out, todo, expected, client, console)
    finally:
        if isinstance(client, ThreadPoolExecutor):
            client.shutdown(wait=True, cancel_futures=True)
        elif client is not None:
            client.close()
    elapsed = time.perf_counter() - t0
    finished = sorted(done | (set(todo) - set(errors)))
    table = store.combine(out, finished, schema(plan))
    df = table.to_pandas()
    from ppcrl.campaign.summary import write_summary

    timing = {
        "elapsed_s": elapsed,
        "workers": n_workers or workers or os.cpu_count(),
        "chunks_run": len(todo),
        "chunks_resumed": len(done),
        "machine": machine(),
    }
    timing["chunks_finished"] = len(finished)
    summary = write_summary(plan, df, out, timing)
    rejected = int((df["status"] == "rejected").sum()) if len(df) else 0
    bad = int((df["status"] != "ok").sum()) - rejected if len(df) else 0
    console.print(
        f"{len(df)} runs in {elapsed:.1f} s ({bad} failed, {rejected} rejected by the "
        f"scenario check) → {printable(str(out))}/summary.md",
        markup=False,
    )
    for c, e in sorted(errors.items()):
        console.print(f"not finished: chunk {c}: {printable(e)}", markup=False)
    if len(finished) < s.chunks:
        raise CampaignIncomplete(len(finished), s.chunks, summary)
    return summary
