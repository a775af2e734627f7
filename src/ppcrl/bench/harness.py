"""The measurements of `ppcrl bench`, in one process (warm-up in fresh subprocesses).

Definitions (all on the default ppc-rl controller, dt = 0.01 s, logging off unless said):
- paper_sim_seconds: median wall time of `run_batch` on the paper scenario (4 UAVs, 60 s,
  logging every step as the scenario asks), after a warm-up run; the real-time factor is
  60 s divided by it.
- naive / solve_ivp agent-step seconds: wall time of the baseline on the paper scenario
  over a short horizon divided by UAVs × steps.
- accuracy_vs_solve_ivp_m: largest |engine − solve_ivp| over the followers' positions at
  the end of the horizon (60 s; 5 s with --quick).
- throughput: batches of paper runs (agents = runs × 4), logging off; agent-steps per
  second from the engine's wall time (best of 3 runs; 1 with --quick above 1,024
  agents). peak_bytes_per_agent is the
  engine's peak memory while it runs a built batch, the batch's arrays included (array
  bytes held plus the tracemalloc peak of `run_batch`, see `measure_throughput`), divided
  by the agents; build_peak_bytes_per_agent is the tracemalloc peak of `build_batch`
  assembling the batch (its temporaries included).
- warm-up: first simulation minus second in a fresh interpreter, with an empty
  NUMBA_CACHE_DIR (cold) and again with the same directory (cached): of one short paper
  run (warmup_seconds_*: the 8-lane variant of the compiled driver, what `ppcrl run`
  compiles) and of a batch of 32 such runs (warmup_seconds_*_batch: the 64-lane variant,
  what batches, sweeps and campaigns compile).
"""

import datetime
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path
from typing import Any

import numba
import numpy as np
from rich.console import Console
from rich.table import Table

from ppcrl.engine.batch import build_batch
from ppcrl.engine.driver import run_batch, worker_count
from ppcrl.engine.setup import Resolved, resolve
from ppcrl.scenario import load_scenario

AGENTS = (4, 64, 1024, 16384, 131072)
UAVS = 4  # followers of the paper scenario


def _paper(duration: float | None = None) -> Resolved:
    sets = [] if duration is None else [f"sim.duration={duration}"]
    return resolve(load_scenario("paper", sets), "ppc-rl")


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def cpu_mhz() -> float | None:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("cpu MHz"):
                return float(line.split(":", 1)[1])
    except (OSError, ValueError):
        pass
    return None


def _warmup(cache_dir: str, mode: str) -> float:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    out = subprocess.run(
        [sys.executable, "-m", "ppcrl.bench.warmup", *([mode] if mode else [])],
        env=env,
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    return float(json.loads(out.strip().splitlines()[-1])["warmup_s"])


def measure_warmup(mode: str = "") -> tuple[float, float]:
    """(cold, cached) warm-up seconds of one paper run ("") or of a batch ("batch")."""
    with tempfile.TemporaryDirectory(prefix="ppcrl-numba-") as d:
        cold = _warmup(d, mode)
        cached = _warmup(d, mode)
    return cold, cached


def measure_paper(repeats: int) -> tuple[float, float, float]:
    """(median s, min s, median s with logging off) of the 60 s paper run after warm-up."""
    r = _paper()
    run_batch(build_batch([r]), log_every=1)
    logged = [run_batch(build_batch([r]), log_every=1).wall_time_s for _ in range(repeats)]
    nolog = [run_batch(build_batch([r]), log_every=0).wall_time_s for _ in range(repeats)]
    return statistics.median(logged), min(logged), statistics.median(nolog)


def _held_bytes(batch: Any) -> int:
    """Bytes of the arrays the batch holds (padded buffers counted whole)."""
    seen: dict[int, int] = {}
    for a in (*batch.params, *batch.state, *batch.acc):
        buf = a.base if isinstance(a.base, np.ndarray) else a
        seen[id(buf)] = buf.nbytes
    return sum(seen.values())


def measure_throughput(
    agents: int, agent_steps: float, min_steps: int, trace_build: bool, extra_runs: int = 2
) -> dict[str, Any]:
    """Throughput and peak memory of batches of paper runs with `agents` followers in all.

    Peak memory of the engine = max(arrays held before padding + the largest padded copy
    (none when the batch comes from `build_batch`), arrays held after padding + the
    tracemalloc peak of `run_batch` itself). The batch
    build's own peak (tracemalloc over `build_batch`) is reported apart: tracing slows
    that Python loop about sixfold, so --quick skips it at the largest size.
    """
    from ppcrl.engine.driver import pad_batch

    runs = max(1, agents // UAVS)
    steps = max(min_steps, min(6000, int(agent_steps / agents)))
    r = _paper(steps * 0.01)
    best = math.inf
    for _ in range(extra_runs):
        best = min(best, run_batch(build_batch([r] * runs), log_every=0).wall_time_s)
    build_peak: float | None = None
    if trace_build:
        tracemalloc.start()
        b = build_batch([r] * runs)
        build_peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    else:
        b = build_batch([r] * runs)
    before = _held_bytes(b)
    kept = {id(a) for a in (*b.params, *b.state, *b.acc)}
    pad_batch(b)  # build_batch allocates padded already: normally nothing is copied
    after = _held_bytes(b)
    largest = max(
        (
            a.base.nbytes
            for a in (*b.params, *b.state, *b.acc)
            if id(a) not in kept and isinstance(a.base, np.ndarray)
        ),
        default=0,
    )
    tracemalloc.start()
    raw = run_batch(b, log_every=0)
    best = min(best, raw.wall_time_s)
    run_peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    del b
    n = runs * UAVS
    peak = max(before + largest, after + run_peak)
    return {
        "agents": n,
        "steps": steps,
        "threads": worker_count(n),
        "agent_steps_per_second": n * steps / best,
        "agent_step_seconds": best / (n * steps),
        "peak_bytes_per_agent": peak / n,
        "held_bytes_per_agent": after / n,
        "build_peak_bytes_per_agent": None if build_peak is None else build_peak / n,
    }


def measure(quick: bool, console: Console) -> dict[str, Any]:
    from ppcrl.bench.naive import run_naive
    from ppcrl.bench.reference import run_reference

    t_start = time.perf_counter()
    res: dict[str, Any] = {
        "quick": quick,
        "date": datetime.datetime.now().isoformat(timespec="seconds"),
        "cpu_count": os.cpu_count(),
        "cpu_model": cpu_model(),
        "python": platform.python_version(),
        "numba": numba.__version__,
        "cpu_mhz": cpu_mhz(),
        "load_average_1min_at_start": os.getloadavg()[0],
    }
    phases: dict[str, float] = {}
    res["phase_seconds"] = phases
    t_phase = time.perf_counter()

    def lap(name: str) -> None:
        nonlocal t_phase
        now = time.perf_counter()
        phases[name] = now - t_phase
        t_phase = now

    with console.status("warm-up in fresh interpreters (cold, then cached)"):
        res["warmup_seconds_cold"], res["warmup_seconds_cached"] = measure_warmup()
        res["warmup_seconds_cold_batch"], res["warmup_seconds_cached_batch"] = measure_warmup(
            "batch"
        )
    lap("warmup")
    with console.status("paper scenario"):
        med, best, nolog = measure_paper(5 if quick else 15)
    res["paper_sim_seconds"] = med
    res["paper_sim_seconds_min"] = best
    res["paper_sim_seconds_nolog"] = nolog
    res["paper_realtime_factor"] = 60.0 / med
    lap("paper")
    with console.status("naive per-UAV Python loop"):
        steps = 100 if quick else 500
        b = build_batch([_paper()])
        t = time.perf_counter()
        run_naive(b, steps)
        res["naive_agent_step_seconds"] = (time.perf_counter() - t) / (steps * UAVS)
        res["naive_steps"] = steps
    lap("naive")
    with console.status("solve_ivp reference"):
        horizon = 5.0 if quick else 60.0
        r = _paper(horizon)
        b = build_batch([r])
        t = time.perf_counter()
        ref, nfev = run_reference(b, r.steps)
        res["solve_ivp_agent_step_seconds"] = (time.perf_counter() - t) / (r.steps * UAVS)
        res["solve_ivp_rhs_evals_per_step"] = nfev / r.steps
        res["solve_ivp_method"] = "DOP853 rtol=1e-12 atol=1e-12, restarted every step"
        run_batch(b, log_every=0)
        S = np.asarray(b.state.S)
        res["accuracy_vs_solve_ivp_m"] = float(np.abs(S[:3].T - ref[:, :3]).max())
        res["accuracy_horizon_s"] = horizon
    lap("solve_ivp")
    thr = []
    for n in AGENTS:
        with console.status(f"throughput, {n} agents"):
            thr.append(
                measure_throughput(
                    n,
                    2e6 if quick else 2e7,
                    100 if quick else 150,
                    trace_build=not quick or n <= 16384,
                    extra_runs=0 if quick and n > 1024 else 2,
                )
            )
        lap(f"throughput_{n}")
    res["throughput"] = thr
    res["ratio_vs_naive"] = {
        str(x["agents"]): res["naive_agent_step_seconds"] / x["agent_step_seconds"] for x in thr
    }
    res["ratio_vs_solve_ivp"] = {
        str(x["agents"]): res["solve_ivp_agent_step_seconds"] / x["agent_step_seconds"] for x in thr
    }
    by = {x["agents"]: x for x in thr}
    res["linearity_131072_vs_16384"] = (
        by[131072]["agent_step_seconds"] / by[16384]["agent_step_seconds"]
    )
    res["load_average_1min_at_end"] = os.getloadavg()[0]
    res["bench_seconds"] = time.perf_counter() - t_start
    return res


TARGETS = (
    (
        "paper 60 s wall (s)",
        lambda r: r["paper_sim_seconds"],
        "≤ 0.030",
        lambda r: r["paper_sim_seconds"] <= 0.030,
    ),
    (
        "real-time factor",
        lambda r: r["paper_realtime_factor"],
        "≥ 2000",
        lambda r: r["paper_realtime_factor"] >= 2000,
    ),
    (
        "agent-steps/s at 131,072",
        lambda r: r["throughput"][-1]["agent_steps_per_second"],
        "≥ 2e7",
        lambda r: r["throughput"][-1]["agent_steps_per_second"] >= 2e7,
    ),
    (
        "× naive at 4",
        lambda r: r["ratio_vs_naive"]["4"],
        "≥ 50",
        lambda r: r["ratio_vs_naive"]["4"] >= 50,
    ),
    (
        "× naive at 16,384",
        lambda r: r["ratio_vs_naive"]["16384"],
        "≥ 500",
        lambda r: r["ratio_vs_naive"]["16384"] >= 500,
    ),
    (
        "t/agent-step 131,072 ÷ 16,384",
        lambda r: r["linearity_131072_vs_16384"],
        "≤ 1.5",
        lambda r: r["linearity_131072_vs_16384"] <= 1.5,
    ),
    (
        "peak bytes/agent (max)",
        lambda r: max(x["peak_bytes_per_agent"] for x in r["throughput"] if x["agents"] >= 1024),
        "≤ 2048",
        lambda r: (
            max(x["peak_bytes_per_agent"] for x in r["throughput"] if x["agents"] >= 1024) <= 2048
        ),
    ),
    (
        "warm-up cold (s)",
        lambda r: r["warmup_seconds_cold"],
        "≤ 5",
        lambda r: r["warmup_seconds_cold"] <= 5,
    ),
    (
        "warm-up cached (s)",
        lambda r: r["warmup_seconds_cached"],
        "≤ 1",
        lambda r: r["warmup_seconds_cached"] <= 1,
    ),
    (
        "warm-up cold, batch (s)",
        lambda r: r["warmup_seconds_cold_batch"],
        "≤ 5",
        lambda r: r["warmup_seconds_cold_batch"] <= 5,
    ),
    (
        "warm-up cached, batch (s)",
        lambda r: r["warmup_seconds_cached_batch"],
        "≤ 1",
        lambda r: r["warmup_seconds_cached_batch"] <= 1,
    ),
    (
        "|engine − solve_ivp| (m)",
        lambda r: r["accuracy_vs_solve_ivp_m"],
        "≤ 1e-6",
        lambda r: r["accuracy_vs_solve_ivp_m"] <= 1e-6,
    ),
)


def print_table(r: dict[str, Any], console: Console) -> None:
    t = Table(
        title=f"ppcrl bench{' --quick' if r['quick'] else ''}: {r['cpu_model']}, "
        f"{r['cpu_count']} CPUs, {r['date']}"
    )
    t.add_column("agents", justify="right")
    t.add_column("threads", justify="right")
    t.add_column("agent-steps/s", justify="right")
    t.add_column("ns/agent-step", justify="right")
    t.add_column("× naive", justify="right")
    t.add_column("× solve_ivp", justify="right")
    t.add_column("peak B/agent", justify="right")
    for x in r["throughput"]:
        a = str(x["agents"])
        t.add_row(
            f"{x['agents']:,}",
            str(x["threads"]),
            f"{x['agent_steps_per_second']:.3g}",
            f"{x['agent_step_seconds'] * 1e9:.0f}",
            f"{r['ratio_vs_naive'][a]:.0f}",
            f"{r['ratio_vs_solve_ivp'][a]:.0f}",
            f"{x['peak_bytes_per_agent']:.0f}",
        )
    console.print(t)
    s = Table(
        title="figures and targets",
        caption=(
            "--quick: shorter runs, one try each above 1,024 agents, so noisier; the "
            "targets are judged on a full run"
        )
        if r["quick"]
        else None,
    )
    s.add_column("figure")
    s.add_column("measured", justify="right")
    s.add_column("target")
    s.add_column("holds")
    s.add_row("naive loop (s/agent-step)", f"{r['naive_agent_step_seconds']:.3g}", "", "")
    s.add_row("solve_ivp (s/agent-step)", f"{r['solve_ivp_agent_step_seconds']:.3g}", "", "")
    for name, get, target, ok in TARGETS:
        v = get(r)
        s.add_row(name, f"{v:.4g}", target, "yes" if ok(r) else "[red]no[/red]")
    console.print(s)


def write_json(r: dict[str, Any], path: Path) -> None:
    from ppcrl.atomic import write_text

    write_text(path, json.dumps(r, indent=2) + "\n")
