"""Run in a fresh interpreter by the benchmark: time the one-off warm-up of the engine.

    python -m ppcrl.bench.warmup [serial|parallel|batch]

Prints one JSON line: import_s (importing ppcrl), first_s (first simulation of a short
paper run: compilation or cache load plus the run), second_s (the same run again) and
warmup_s = first_s − second_s. NUMBA_CACHE_DIR decides whether the cache is cold.
`batch` simulates 32 paper runs at once instead of one: that batch takes the 64-lane
variant of the compiled driver, a lone run the 8-lane one, so each compiles its own.
"""

import json
import sys
import time


def main() -> None:
    t0 = time.perf_counter()
    from ppcrl.engine.batch import build_batch
    from ppcrl.engine.driver import run_batch
    from ppcrl.engine.setup import resolve
    from ppcrl.scenario import load_scenario

    run = resolve(load_scenario("paper", ["sim.duration=0.05"]))
    t1 = time.perf_counter()
    mode = sys.argv[1] if len(sys.argv) > 1 else ""
    parallel = None if mode in ("", "batch") else mode == "parallel"
    runs = [run] * (32 if mode == "batch" else 1)
    run_batch(build_batch(runs), parallel=parallel)
    t2 = time.perf_counter()
    run_batch(build_batch(runs), parallel=parallel)
    t3 = time.perf_counter()
    print(
        json.dumps(
            {
                "import_s": t1 - t0,
                "first_s": t2 - t1,
                "second_s": t3 - t2,
                "warmup_s": (t2 - t1) - (t3 - t2),
            }
        )
    )


if __name__ == "__main__":
    main()
