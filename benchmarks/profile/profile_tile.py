"""Where the engine's time goes: a sampling profile of the tile kernel at scale (Linux perf).

    python benchmarks/profile/profile_tile.py [--agents 131072] [--steps 300] [--batches 3]

Builds `--batches` batches of paper runs (agents = runs × 4, logging off), compiles, then
runs them one after the other while `perf record -e cpu-clock` samples this process (so
the build and the compile are not in the profile). Samples are attributed to the kernel and
to each lane loop it calls by address (their entry points from `ppcrl.core.variants`: each
sample goes to the nearest entry below it); the rest is named by perf's own symbols
(NumPy, Python, the OS). Prints one line per place with its share of the samples, then the
engine's ns per agent-step over the profiled runs. Needs `perf` on PATH and permission to
attach to one's own processes (kernel.perf_event_paranoid ≤ 2).
"""

import argparse
import collections
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _child(agents: int, steps: int, batches: int, out: Path) -> None:
    from ppcrl.bench.harness import UAVS, _paper
    from ppcrl.core.variants import BY_ADDRESS, tiles_for
    from ppcrl.engine.batch import build_batch
    from ppcrl.engine.driver import run_batch

    run = _paper(steps * 0.01)
    runs = max(1, agents // UAVS)
    run_batch(build_batch([run] * min(runs, 64)), log_every=0)  # compile
    built = [build_batch([run] * runs) for _ in range(batches)]
    variant = tiles_for(7)
    addresses = variant.addresses or ()
    entries = {name: a for (name, _, _), a in zip(BY_ADDRESS, addresses, strict=True)}
    for cres in variant.kernel.overloads.values():
        entries["kernel"] = int(cres.library.get_pointer_to_function(cres.fndesc.llvm_func_name))
    (out / "entries.json").write_text(json.dumps(entries))
    (out / "ready").touch()
    while not (out / "go").exists():
        time.sleep(0.05)
    wall = 0.0
    for b in built:
        raw = run_batch(b, log_every=0)
        wall += raw.wall_time_s
    (out / "result.json").write_text(
        json.dumps({"ns_per_agent_step": wall / (batches * runs * UAVS * steps) * 1e9})
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--agents", type=int, default=131072)
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--batches", type=int, default=3)
    ap.add_argument("--child", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child:
        _child(a.agents, a.steps, a.batches, Path(a.child))
        return 0
    if shutil.which("perf") is None:
        print("profile_tile: perf is not on PATH (install linux-perf)", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        child = subprocess.Popen(
            [
                sys.executable,
                __file__,
                "--agents",
                str(a.agents),
                "--steps",
                str(a.steps),
                "--batches",
                str(a.batches),
                "--child",
                tmp,
            ]
        )
        while not (out / "ready").exists():
            if child.poll() is not None:
                print("profile_tile: the run failed before profiling", file=sys.stderr)
                return 1
            time.sleep(0.1)
        data = out / "perf.data"
        perf = subprocess.Popen(
            [
                "perf",
                "record",
                "-q",
                "-e",
                "cpu-clock",
                "-F",
                "2000",
                "-p",
                str(child.pid),
                "-o",
                str(data),
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        time.sleep(0.5)
        (out / "go").touch()
        child.wait()
        perf.send_signal(2)
        perf.wait()
        if child.returncode != 0 or not data.exists():
            print("profile_tile: perf recorded nothing (perf_event_paranoid?)", file=sys.stderr)
            return 1
        lines = subprocess.run(
            ["perf", "script", "-i", str(data), "-F", "ip,sym"],
            capture_output=True,
            text=True,
            env=dict(os.environ),
        ).stdout
        entries = sorted((v, k) for k, v in json.loads((out / "entries.json").read_text()).items())
        result = json.loads((out / "result.json").read_text())
    counts: collections.Counter[str] = collections.Counter()
    span = 1 << 20  # no compiled function here is near 1 MiB
    for line in lines.splitlines():
        parts = line.split()
        if not parts:
            continue
        ip = int(parts[0], 16)
        name = None
        for entry, fn in entries:
            if entry <= ip < entry + span:
                name = fn
        counts[name or ("other: " + (parts[1] if len(parts) > 1 else "?"))] += 1
    total = sum(counts.values())
    print(f"{total} samples; {a.agents} agents, {a.steps} steps, {a.batches} batches")
    for name, n in counts.most_common(15):
        print(f"{100 * n / total:6.1f} %  {name}")
    print(f"{result['ns_per_agent_step']:.1f} ns per agent-step over the profiled runs")
    return 0


if __name__ == "__main__":
    sys.exit(main())
