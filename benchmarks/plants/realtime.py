"""How much faster than real time the JSBSim plant flies: docs/performance.md's figures.

Run: python benchmarks/plants/realtime.py (about two minutes). Three runs each, the median
reported: `paper-6dof` (4 Aerosonde UAVs, 60 s) and a 100-aircraft grid of them (10 s),
ppc-rl, logging off, on one core (the Python-level driver is single-threaded). The
real-time factor is simulated seconds per wall second, trim and set-up included.
"""

import statistics
import time

import ppcrl

CASES = {
    "paper-6dof, 4 aircraft, 60 s": ("paper-6dof", {}),
    "100 aircraft (grid, 30 m), 10 s": (
        "paper-6dof",
        {
            "sim.duration": 10.0,
            "followers.pattern": {"kind": "grid", "count": 100, "spacing": 30.0},
            "followers.initial_error_fraction": 0.5,
        },
    ),
}


def main() -> None:
    print("| case | wall (s), median of 3 | real-time factor |")
    print("|---|--:|--:|")
    for label, (name, sets) in CASES.items():
        unset = ["followers.uavs"] if "followers.pattern" in sets else []
        walls = []
        for _ in range(3):
            sc = ppcrl.load_scenario(name, sets, unset=unset)
            t0 = time.perf_counter()
            ppcrl.simulate(sc, log_every=0)
            walls.append(time.perf_counter() - t0)
        wall = statistics.median(walls)
        print(f"| {label} | {wall:.2f} | {sc.sim.duration / wall:.1f}× |", flush=True)


if __name__ == "__main__":
    main()
