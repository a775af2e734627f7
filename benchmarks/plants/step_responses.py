"""The autopilot's step responses on the Aerosonde and on the wheel's J3Cub, and their
fitted first-order rates: docs/plants.md's table. Run: python
benchmarks/plants/step_responses.py (about 20 s)."""

import math

from ppcrl.plants import steps

STEPS = (
    ("speed", 2.0, "m/s"),
    ("speed", -2.0, "m/s"),
    ("course", math.radians(30.0), "rad"),
    ("course", -math.radians(30.0), "rad"),
    ("pitch", math.radians(5.0), "rad"),
    ("pitch", -math.radians(5.0), "rad"),
)


def main() -> None:
    print("| aircraft | channel | step | fitted η (1/s) | overshoot | 90% rise (s) |")
    print("|---|---|--:|--:|--:|--:|")
    for aircraft, channel, size, unit in ((a, *s) for a in ("aerosonde", "J3Cub") for s in STEPS):
        t, x, x0 = steps.response(channel, size, aircraft=aircraft)
        eta = steps.first_order(t, x, x0, size)
        frac = (x - x0) / size
        rise = float(t[frac >= 0.9][0] - 1.0) if (frac >= 0.9).any() else math.nan
        shown = f"{math.degrees(size):+.0f}°" if unit == "rad" else f"{size:+g} m/s"
        over = steps.overshoot(x, x0, size)
        print(f"| {aircraft} | {channel} | {shown} | {eta:.2f} | {over:.1%} | {rise:.2f} |")


if __name__ == "__main__":
    main()
