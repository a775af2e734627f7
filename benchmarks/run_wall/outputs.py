"""What each output adds to a warm `ppcrl run paper`.

    python benchmarks/run_wall/outputs.py [--repeats 6]

Two measurements, medians over the repeats, with the CPU model:

- the installed `ppcrl run paper` with every output, with `--no-acmi` and with
  `--no-figures`, each a fresh process, the three interleaved in every repeat (so a drift
  of the machine's speed touches all three alike);
- inside one process set up as the drawer is (`ppcrl.drawer._ready`: matplotlib imported,
  a first figure rendered), the time of each figure and of the 3-D views (PNG and page),
  drawn one after the other into a temporary folder.

Run bench_run_wall.py first if the Numba cache may be empty.
"""

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

VARIANTS = {"every output": [], "--no-acmi": ["--no-acmi"], "--no-figures": ["--no-figures"]}


def _command(extra: list[str]) -> float:
    script = Path(sys.executable).with_name("ppcrl")
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        subprocess.run(
            [str(script), "run", "paper", "--out", str(Path(d) / "run"), *extra],
            check=True,
            stdout=subprocess.DEVNULL,
        )
        return time.perf_counter() - t0


def _drawing(repeats: int) -> dict[str, list[float]]:
    import ppcrl
    from ppcrl import drawer
    from ppcrl.figures import FIGURES, save_figures
    from ppcrl.writers import write_views

    res = ppcrl.simulate("paper")
    drawer._ready()
    times: dict[str, list[float]] = {}
    with tempfile.TemporaryDirectory() as d:
        for _ in range(repeats):
            for name in FIGURES:
                t0 = time.perf_counter()
                save_figures(res, Path(d) / "figures", [name])
                times.setdefault(name, []).append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            write_views(res, Path(d))
            times.setdefault("3-D views", []).append(time.perf_counter() - t0)
    return times


def _show(title: str, times: dict[str, list[float]]) -> None:
    print(title)
    for name, values in times.items():
        runs = " ".join(f"{v:.2f}" for v in values)
        print(f"  {name:22s} {statistics.median(values):6.3f} s  ({runs})")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=6)
    args = ap.parse_args()
    from ppcrl.bench.harness import cpu_model

    print(f"machine: {cpu_model()}")
    _command([])  # fill the cache if it is empty
    walls: dict[str, list[float]] = {name: [] for name in VARIANTS}
    for _ in range(args.repeats):
        for name, extra in VARIANTS.items():
            walls[name].append(_command(extra))
    _show("ppcrl run paper, wall (s), interleaved:", walls)
    drawn = _drawing(args.repeats)
    _show("drawn in one warm process (s):", drawn)
    total = sum(statistics.median(v) for v in drawn.values())
    print(f"  {'all, one after another':22s} {total:6.3f} s")


if __name__ == "__main__":
    main()
