"""Where a warm `ppcrl run paper` spends its wall time, stage by stage.

    python benchmarks/run_wall/stages.py [--repeats 3]

Each repeat is a fresh interpreter (the imports are part of what a user waits for) that
does what `ppcrl run` does, in its order: the drawer forked first (`ppcrl.drawer`), then
the engine imported, the scenario loaded and checked, the run simulated and handed to
the drawer, the time series and Tacview file written, the drawer waited for. Each line
is the time since the one before it (this process's stages), and the drawer's own
stages, timed inside it, as the moments they ended (seconds since the start). Prints the
median of each over the repeats and the CPU model. The interpreter's teardown after the
last stage (≈ 0.07 s with the CLI's gc.freeze()) is not counted. Run bench_run_wall.py
first if the Numba cache may be empty.
"""

import argparse
import json
import statistics
import subprocess
import sys

STAGES = r"""
import gc, json, os, sys, tempfile, time
gc.set_threshold(10_000, 10, 10)  # as ppcrl.cli.main
t0 = last = time.perf_counter()
out = {}
def lap(name):
    global last
    now = time.perf_counter(); out[name] = now - last; last = now
from pathlib import Path
from ppcrl.cli import app
from ppcrl import drawer
read, write = os.pipe()
def ready():
    drawer._ready(); os.write(write, f"ready {time.perf_counter() - t0}\n".encode())
def work(payload):
    os.write(write, f"given {time.perf_counter() - t0}\n".encode())
    drawer._work(payload); os.write(write, f"drawn {time.perf_counter() - t0}\n".encode())
job = drawer.Standby(ready, work)
lap("python, the CLI, the drawer forked")
import ppcrl.output as O
lap("the engine imported")
sc, _ = O.prepare("paper", None, None, O.RunOptions()); lap("scenario loaded and checked")
res = O.simulate(sc); lap("simulated")
d = Path(tempfile.mkdtemp())
O.write_metrics(d / "metrics.json", res.metrics)
job.give((res, d)); lap("handed to the drawer")
O.write_timeseries(res, d / "timeseries.parquet"); lap("time series (Parquet)")
O.write_acmi_file(res, d / "flight.acmi", 20.0, False); lap("Tacview file")
job.join(); lap("waiting for the drawer")
out["total"] = time.perf_counter() - t0
os.close(write)
with os.fdopen(read) as marks:
    for line in marks:
        what, at = line.split()
        out[f"drawer {what} at"] = float(at)
print(json.dumps(out))
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    from ppcrl.bench.harness import cpu_model

    print(f"machine: {cpu_model()}")
    runs = [
        json.loads(
            subprocess.run(
                [sys.executable, "-c", STAGES], capture_output=True, text=True, check=True
            )
            .stdout.strip()
            .splitlines()[-1]
        )
        for _ in range(args.repeats)
    ]
    for name in runs[0]:
        values = [r[name] for r in runs]
        print(
            f"{name:36s} {statistics.median(values):6.2f} s  "
            f"({' '.join(f'{v:.2f}' for v in values)})"
        )


if __name__ == "__main__":
    main()
