"""The leader's path as the engine flies it: a schedule of segments, course rates ramped.

A scenario's segments state target speed, course rate and target pitch from their start
on; as stated, the course rate is a step at each start. With
``leader.course_accel_deg_s2`` finite the rate instead ramps towards each segment's at
most that fast: the path is then handed to the engine as a staircase of sub-segments,
one every RAMP_STEP while the rate moves (each holds the rate the ramp has reached), so
the engine's segment lookup is unchanged. A formation in the leader's frame needs this:
a step in the course rate is a step in a far slot's velocity (docs/design.md, 15).
"""

import math

from ppcrl.errors import ScenarioError
from ppcrl.scenario.schema import Leader

#: seconds between the sub-segments of a ramp
RAMP_STEP = 0.1
#: most (sub-)segments a path may have
MAX_SEGMENTS = 20_000


def segments(leader: Leader, duration: float) -> list[tuple[float, float, float, float]]:
    """(start s, target speed m/s, course rate rad/s, target pitch rad) rows from t = 0."""
    rows = [(0.0, leader.speed, 0.0, math.radians(leader.pitch_deg))]
    rows += [
        (s.start, s.speed, math.radians(s.course_rate_deg_s), math.radians(s.pitch_deg))
        for s in leader.segments
    ]
    accel = math.radians(leader.course_accel_deg_s2)
    if math.isinf(accel):
        return rows
    step = accel * RAMP_STEP
    out: list[tuple[float, float, float, float]] = []
    rate = 0.0
    for i, (start, speed, target, pitch) in enumerate(rows):
        end = min(rows[i + 1][0] if i + 1 < len(rows) else math.inf, duration)
        j = 0
        while True:
            t = start + j * RAMP_STEP
            if j > 0 and t >= end - 1e-9:
                break
            rate = (
                target if abs(target - rate) <= step else rate + math.copysign(step, target - rate)
            )
            out.append((t, speed, rate, pitch))
            if rate == target:
                break
            j += 1
        if len(out) > MAX_SEGMENTS:
            raise ScenarioError(
                "leader.course_accel_deg_s2",
                f"ramps the path into more than {MAX_SEGMENTS} sub-segments; raise it",
            )
    return out
