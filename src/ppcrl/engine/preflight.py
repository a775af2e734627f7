"""Pre-flight: what a run will need, estimated from its scenario before anything starts.

The estimate counts the arrays a run holds (`ppcrl.engine.driver.run_batch`): the logged
time series, (samples, variables, UAVs) float64 plus the leader's six, the agents' records
and, when outputs are written, the long table `Result.to_pandas` builds for Parquet (about
the log's size again). A scenario whose estimate exceeds the memory this machine has free is
rejected with the estimate and the fields that drive it, instead of dying with MemoryError
after the whole simulation.
"""

import os
from typing import NamedTuple

from ppcrl.core import layout as L
from ppcrl.errors import ScenarioError
from ppcrl.scenario.schema import Scenario

#: bytes per agent the engine holds with logging off (`ppcrl bench`: 1.4–2.0 kB), rounded up
AGENT_BYTES = 4096
#: agent-steps per second assumed for the time estimate: a 2-core machine's campaign rate
#: (docs/performance.md); a guide, not a promise
AGENT_STEPS_PER_S = 5e6


class Estimate(NamedTuple):
    """steps: control steps; samples: logged samples; variables: logged per follower;
    uavs: followers; bytes: peak memory (B); seconds: run time at AGENT_STEPS_PER_S."""

    steps: int
    samples: int
    variables: int
    uavs: int
    bytes: int
    seconds: float


def estimate(scenario: Scenario, outputs: bool = True) -> Estimate:
    """Memory and time a run of `scenario` needs (outputs: the long table is built too)."""
    steps = round(scenario.sim.duration / scenario.sim.dt)
    every = scenario.sim.log_every
    samples = steps // every + 1 if every else 0
    m = scenario.followers.count()
    nvars = len(L.LOG_NAMES_FIXED) + 2 * scenario.controller.rbf.nodes
    log = samples * (nvars * m + 6) * 8
    table = samples * m * (nvars + 8) * 8 if outputs else 0
    total = m * AGENT_BYTES + log + table
    return Estimate(steps, samples, nvars, m, total, steps * m / AGENT_STEPS_PER_S)


def available_memory() -> int | None:
    """Bytes of memory free for a new allocation (Linux MemAvailable), None if unknown."""
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, AttributeError):
        return None


def size(n: float) -> str:
    """Bytes as a short human figure: 12.3 GB."""
    for unit in ("B", "kB", "MB", "GB", "TB"):
        if n < 1000 or unit == "TB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1000
    return f"{n:.1f} TB"  # pragma: no cover


def check(scenario: Scenario, outputs: bool = True) -> Estimate:
    """The estimate, or ScenarioError when it exceeds the machine's free memory."""
    est = estimate(scenario, outputs)
    free = available_memory()
    if free is not None and est.bytes > free:
        raise ScenarioError(
            "scenario",
            f"needs about {size(est.bytes)} of memory ({est.samples} samples × "
            f"{est.variables} variables × {est.uavs} UAVs logged, {est.uavs} agents), more "
            f"than the {size(free)} free here; raise sim.log_every, shorten sim.duration or "
            "fly fewer followers",
        )
    return est
