"""What is legal but suspicious in a scenario: one line each, printed as warnings.

A scenario that passes validation can still say something its author likely did not mean:
a leader flying outside the speed envelope, a degree field holding what looks like a value
in radians, a leader below the ground, a leg of the path that starts after the run ends.
"""

import math

from ppcrl.scenario.schema import Scenario

#: a non-zero angle this small in a *_deg field is more likely radians
RADIAN_LIKE = 2 * math.pi


def _radian_like(x: float | None) -> bool:
    return x is not None and 0 < abs(x) <= RADIAN_LIKE and not float(x).is_integer()


def suspicious(sc: Scenario, acmi_rate_hz: float | None = None) -> list[str]:
    """'field: what looks wrong' lines (empty when nothing does)."""
    out: list[str] = []
    env, lead = sc.envelope, sc.leader
    speeds = [("leader.speed", lead.speed)]
    speeds += [(f"leader.segments.{k}.speed", s.speed) for k, s in enumerate(lead.segments)]
    for name, v in speeds:
        if not env.speed_min <= v <= env.speed_max:
            out.append(
                f"{name}: {v:g} m/s lies outside the envelope [{env.speed_min:g}, "
                f"{env.speed_max:g}] m/s the followers are held to"
            )
    angles: list[tuple[str, float | None]] = [
        ("leader.course_deg", lead.course_deg),
        ("leader.pitch_deg", lead.pitch_deg),
    ]
    for k, f in enumerate(sc.followers.uavs or []):
        angles += [(f"followers.uavs.{k}.course_deg", f.course_deg)]
        angles += [(f"followers.uavs.{k}.pitch_deg", f.pitch_deg)]
    for name, a in angles:
        if _radian_like(a):
            out.append(f"{name}: {a:g}° looks like a value in radians (the field takes degrees)")
    if sc.origin.altitude_m + lead.position[2] < 0:
        out.append(
            f"leader.position: the leader starts {-(sc.origin.altitude_m + lead.position[2]):g}"
            " m below the ellipsoid (origin.altitude_m + z < 0)"
        )
    for k, s in enumerate(lead.segments):
        if s.start >= sc.sim.duration:
            out.append(
                f"leader.segments.{k}.start: {s.start:g} s is at or after the end of the run "
                f"({sc.sim.duration:g} s); the segment is never flown"
            )
    if acmi_rate_hz is not None and sc.sim.log_every:
        top = 1.0 / (sc.sim.dt * sc.sim.log_every)
        if acmi_rate_hz > top:
            out.append(
                f"--acmi-rate: {acmi_rate_hz:g} frames/s is capped at {top:g} (one per logged "
                "sample: 1/(sim.dt·sim.log_every))"
            )
    return out
