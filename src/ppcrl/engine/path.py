"""The leader's path as the engine flies it: a schedule of segments, course rates ramped.

A scenario's segments state target speed, course rate and target pitch from their start
on; as stated, the course rate is a step at each start. A mission (`leader.waypoints`,
then an optional `leader.loiter`) is compiled into such segments: a straight leg to each
waypoint, a fly-by arc of the waypoint's radius onto the next leg (its course rate
v/R), then the loiter circle; each turn is checked against the bank limit
(R ≥ v²/(g tan φ_max)). With
``leader.course_accel_deg_s2`` finite the rate instead ramps towards each segment's at
most that fast: the path is then handed to the engine as a staircase of sub-segments,
one every RAMP_STEP while the rate moves (each holds the rate the ramp has reached), so
the engine's segment lookup is unchanged. A formation in the leader's frame needs this:
a step in the course rate is a step in a far slot's velocity (docs/design.md, 15).
``leader.pitch_slew_deg_s`` likewise moves the target pitch at most that fast (the
leader's pitch rate k_θ (θ_target − θ) is then continuous: slots that pitch with the
leader need it, as turning ones need the course ramp).
"""

import math

from ppcrl.errors import ScenarioError
from ppcrl.scenario.schema import Leader

#: seconds between the sub-segments of a ramp
RAMP_STEP = 0.1
#: most (sub-)segments a path may have
MAX_SEGMENTS = 20_000


G0 = 9.80665


def _min_radius(speed: float, bank_max_deg: float) -> float:
    return speed * speed / (G0 * math.tan(math.radians(bank_max_deg)))


def mission(leader: Leader) -> list[tuple[float, float, float, float]]:
    """The waypoint mission as (start, speed, course rate, pitch) rows; ScenarioError
    naming the waypoint whose turn the bank limit or the leg's length cannot fly."""
    north, east = leader.position[0], leader.position[1]
    course = math.radians(leader.course_deg)
    wps = leader.waypoints
    first = math.atan2(wps[0].position[1] - east, wps[0].position[0] - north)
    off = math.degrees(_wrap(first - course))
    if abs(off) > 0.5:
        raise ScenarioError(
            "leader.waypoints.0",
            f"the leader must start heading for it: set leader.course_deg to "
            f"{math.degrees(first) % 360:.1f} (it is {off:+.1f}° off)",
        )
    rows: list[tuple[float, float, float, float]] = []
    t = 0.0
    for k, wp in enumerate(wps):
        v, radius = wp.speed, wp.turn_radius_m
        need = _min_radius(v, leader.bank_max_deg)
        if radius < need:
            raise ScenarioError(
                f"leader.waypoints.{k}.turn_radius_m",
                f"{radius:g} m is below the {need:.1f} m a {v:g} m/s turn needs at "
                f"{leader.bank_max_deg:g}° bank",
            )
        bearing = math.atan2(wp.position[1] - east, wp.position[0] - north)
        dist = math.hypot(wp.position[0] - north, wp.position[1] - east)
        if k + 1 < len(wps):
            nxt = wps[k + 1].position
            turn = _wrap(math.atan2(nxt[1] - wp.position[1], nxt[0] - wp.position[0]) - bearing)
        else:
            turn = 0.0
        before = radius * math.tan(abs(turn) / 2)
        leg = dist - before
        if leg < -1e-9 or (k > 0 and leg < 0):
            raise ScenarioError(
                f"leader.waypoints.{k}",
                f"its turn starts {before:.1f} m before it, but the leg to it is only "
                f"{dist:.1f} m (move it, or give a smaller turn_radius_m)",
            )
        rows.append((t, v, 0.0, 0.0))
        t += max(leg, 0.0) / v
        if turn != 0.0:
            rows.append((t, v, math.copysign(v / radius, turn), 0.0))
            t += abs(turn) * radius / v
            course = bearing + turn
            north = wp.position[0] + before * math.cos(course)
            east = wp.position[1] + before * math.sin(course)
        else:
            north, east = wp.position[0], wp.position[1]
    if leader.loiter is not None:
        v = wps[-1].speed
        need = _min_radius(v, leader.bank_max_deg)
        if leader.loiter.radius_m < need:
            raise ScenarioError(
                "leader.loiter.radius_m",
                f"{leader.loiter.radius_m:g} m is below the {need:.1f} m a {v:g} m/s turn "
                f"needs at {leader.bank_max_deg:g}° bank",
            )
        sign = 1.0 if leader.loiter.direction == "right" else -1.0
        rows.append((t, v, sign * v / leader.loiter.radius_m, 0.0))
    return rows


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def segments(leader: Leader, duration: float) -> list[tuple[float, float, float, float]]:
    """(start s, target speed m/s, course rate rad/s, target pitch rad) rows from t = 0."""
    if leader.waypoints:
        rows = mission(leader)
    else:
        rows = [(0.0, leader.speed, 0.0, math.radians(leader.pitch_deg))]
        rows += [
            (s.start, s.speed, math.radians(s.course_rate_deg_s), math.radians(s.pitch_deg))
            for s in leader.segments
        ]
    accel = math.radians(leader.course_accel_deg_s2)
    slew = math.radians(leader.pitch_slew_deg_s)
    if math.isinf(accel) and math.isinf(slew):
        return rows
    out: list[tuple[float, float, float, float]] = []
    rate, pitch = 0.0, rows[0][3]
    for i, (start, speed, target, target_pitch) in enumerate(rows):
        end = min(rows[i + 1][0] if i + 1 < len(rows) else math.inf, duration)
        j = 0
        while True:
            t = start + j * RAMP_STEP
            if j > 0 and t >= end - 1e-9:
                break
            rate = _towards(rate, target, accel * RAMP_STEP)
            pitch = _towards(pitch, target_pitch, slew * RAMP_STEP)
            out.append((t, speed, rate, pitch))
            if rate == target and pitch == target_pitch:
                break
            j += 1
        if len(out) > MAX_SEGMENTS:
            field = (
                "leader.course_accel_deg_s2" if not math.isinf(accel) else "leader.pitch_slew_deg_s"
            )
            raise ScenarioError(
                field, f"ramps the path into more than {MAX_SEGMENTS} sub-segments; raise it"
            )
    return out


def _towards(value: float, target: float, step: float) -> float:
    """value moved towards target by at most step (inf: to it)."""
    if abs(target - value) <= step:
        return target
    return value + math.copysign(step, target - value)
