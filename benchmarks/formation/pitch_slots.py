"""Pitching slots in a climbing turn: the numbers of docs/design.md, departure 15 (pitch).

Run: python benchmarks/formation/pitch_slots.py (about a minute; prints one line per case).
"""

import ppcrl

CLIMB = {
    "leader.segments": [
        {"start": 10.0, "speed": 20.0, "pitch_deg": 10.0},
        {"start": 30.0, "speed": 20.0, "course_rate_deg_s": 6.0, "pitch_deg": 10.0},
        {"start": 45.0, "speed": 20.0},
    ],
    "sim.duration": 60.0,
    "followers.pattern.count": 7,
    "formation.frame": "leader",
    "leader.course_accel_deg_s2": 2.0,
}
for name, extra in {
    "pitch, slew 2°/s": {"formation.pitch": True, "leader.pitch_slew_deg_s": 2.0},
    "pitch, slew 5°/s": {"formation.pitch": True, "leader.pitch_slew_deg_s": 5.0},
    "pitch, stepped": {"formation.pitch": True},
    "level slots, slew 2°/s": {"leader.pitch_slew_deg_s": 2.0},
    "level slots, stepped": {},
}.items():
    r = ppcrl.simulate(ppcrl.load_scenario("vee-manoeuvre", {**CLIMB, **extra}))
    m = r.metrics
    worst = m["max_funnel_ratio"]
    print(f"{name:24s} violations {m['funnel_violations']:5d}  worst |w|/zeta {worst:.3f}")
