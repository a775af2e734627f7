"""The Aerosonde autopilot's step responses and their fitted first-order rates:
docs/plants.md's table. Run: python benchmarks/plants/step_responses.py (about 10 s)."""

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
    print("| channel | step | fitted η (1/s) | overshoot | 90% rise (s) |")
    print("|---|--:|--:|--:|--:|")
    for channel, size, unit in STEPS:
        t, x, x0 = steps.response(channel, size)
        eta = steps.first_order(t, x, x0, size)
        frac = (x - x0) / size
        rise = float(t[frac >= 0.9][0] - 1.0) if (frac >= 0.9).any() else math.nan
        shown = f"{math.degrees(size):+.0f}°" if unit == "rad" else f"{size:+g} m/s"
        print(
            f"| {channel} | {shown} | {eta:.2f} | {steps.overshoot(x, x0, size):.1%} | {rise:.2f} |"
        )


if __name__ == "__main__":
    main()
