"""Wall time of `ppcrl run paper` as a user waits for it, every output on.

    python benchmarks/run_wall/bench_run_wall.py [--repeats 3] [--cold]

Runs the installed `ppcrl run paper --out <temp>` in a fresh process `--repeats` times with
the user's Numba cache (warm: the first run fills it if needed and is not counted), and
with --cold also with an empty NUMBA_CACHE_DIR each time. Prints each wall time and the
median, and the CPU model, since the figures depend on the machine. ppcrl's bytecode is
written first (`compileall`, as a wheel install does and `make run` does; quick when
fresh), so that PYTHONDONTWRITEBYTECODE or an editable install does not time the
compilation of ppcrl's sources.
"""

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _ppcrl() -> list[str]:
    script = Path(sys.executable).with_name("ppcrl")
    if script.is_file():
        return [str(script)]
    return [sys.executable, "-c", "import sys; from ppcrl.cli import main; sys.exit(main())"]


def _once(env: dict[str, str]) -> float:
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        subprocess.run(
            [*_ppcrl(), "run", "paper", "--out", str(Path(d) / "run")],
            env=env,
            check=True,
            stdout=subprocess.DEVNULL,
        )
        return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--cold", action="store_true", help="also time runs with an empty cache")
    args = ap.parse_args()
    from ppcrl.bench.harness import cpu_model

    print(f"machine: {cpu_model()}, {os.cpu_count()} logical CPUs")
    import compileall

    import ppcrl

    compileall.compile_dir(Path(ppcrl.__file__).parent, quiet=1)
    env = dict(os.environ)
    _once(env)  # fill the cache if it is empty
    warm = [_once(env) for _ in range(args.repeats)]
    print("warm ppcrl run paper (s):", " ".join(f"{w:.2f}" for w in warm))
    print(f"warm median: {statistics.median(warm):.2f} s (target ≤ 2 s)")
    if args.cold:
        cold = []
        for _ in range(args.repeats):
            with tempfile.TemporaryDirectory() as cache:
                cold.append(_once(dict(env, NUMBA_CACHE_DIR=cache)))
        print("cold ppcrl run paper (s):", " ".join(f"{c:.2f}" for c in cold))
        print(f"cold median: {statistics.median(cold):.2f} s (target ≤ 10 s)")


if __name__ == "__main__":
    main()
