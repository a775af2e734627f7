"""Where a warm `ppcrl run paper` spends its wall time, stage by stage, in one process.

    python benchmarks/run_wall/stages.py [--repeats 3]

Each repeat is a fresh interpreter (the imports are part of what a user waits for); the
stages are those of `ppcrl.output.run_to_dir`, in its order, with the forked child's
figures timed inside the child. Prints the median of each stage over the repeats and
the CPU model. Run bench_run_wall.py first if the Numba cache may be empty.
"""

import argparse
import json
import statistics
import subprocess
import sys

STAGES = r"""
import json, sys, tempfile, time
t0 = last = time.perf_counter()
out = {}
def lap(name):
    global last
    now = time.perf_counter(); out[name] = now - last; last = now
from pathlib import Path
import ppcrl.output as O
from ppcrl.cli import app
lap("imports")
sc, _ = O.prepare("paper", None, None, O.RunOptions()); lap("load and check")
res = O.simulate(sc); lap("simulate")
d = Path(tempfile.mkdtemp())
O.write_metrics(d / "metrics.json", res.metrics)
from ppcrl.figures import FIGURES, save_figures
from ppcrl.forked import Job
from ppcrl.writers import write_acmi_file, write_timeseries, write_views
lap("matplotlib import")
read, write = __import__("os").pipe()
def child():
    t = time.perf_counter(); save_figures(res, d / "figures", O.CHILD_FIGURES)
    __import__("os").write(write, str(time.perf_counter() - t).encode())
job = Job(child)
write_timeseries(res, d / "timeseries.parquet"); lap("time series (Parquet)")
write_acmi_file(res, d / "flight.acmi", 20.0, False); lap("Tacview file")
save_figures(res, d / "figures", [f for f in FIGURES if f not in O.CHILD_FIGURES])
lap("figures drawn here")
write_views(res, d); lap("3-D PNG and page")
job.join(); lap("waiting for the child")
out["figures in the child (parallel)"] = float(__import__("os").read(read, 64))
out["total"] = time.perf_counter() - t0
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
            f"{name:34s} {statistics.median(values):6.2f} s  "
            f"({' '.join(f'{v:.2f}' for v in values)})"
        )


if __name__ == "__main__":
    main()
