"""Step responses of an aircraft under its autopilot, and the first-order rates fitted to
them: what docs/plants.md reports and what a scenario can take as the controller's η.

`response` flies one trimmed aircraft straight and level, steps one command channel
(speed, course or flight-path angle) at t = 1 s and records the channel; `first_order`
fits x(t) = x₀ + Δ (1 − e^(−η (t − t₀))) to it by least squares over η.
"""

import math

import numpy as np

from ppcrl.plants.jsbsim_plant import JSBSimPlant

CHANNELS = ("speed", "course", "pitch")


def response(
    channel: str,
    size: float,
    speed: float = 25.0,
    seconds: float = 15.0,
    dt: float = 0.01,
    aircraft: str = "aerosonde",
) -> tuple[np.ndarray, np.ndarray, float]:
    """(t (n,), x (n,), x₀): the channel's value (m/s or rad) after a step of `size` (m/s or
    rad) at t = 1 s, from level flight at `speed` (m/s) at 500 m."""
    j = CHANNELS.index(channel) + 3
    plant = JSBSimPlant(aircraft=aircraft)
    state = np.array([[0.0], [0.0], [500.0], [speed], [0.0], [0.0]])
    n = round(seconds / dt)
    cmd = state[3:6].copy()
    agents = np.zeros(1, dtype=np.int64)
    out = np.empty(n)
    x0 = float(state[j, 0])
    for k in range(n):
        if k * dt >= 1.0:
            cmd[j - 3, 0] = x0 + size
        state = plant.step(state, cmd, np.ones((3, 1)), np.zeros((3, 1)), dt, agents)
        out[k] = state[j, 0]
    return np.arange(1, n + 1) * dt, out, x0


def first_order(t: np.ndarray, x: np.ndarray, x0: float, size: float, t0: float = 1.0) -> float:
    """The rate η (1/s) of the first-order step x₀ + size (1 − e^(−η (t − t₀))) closest to
    x(t) (least squares over a grid, then refined)."""
    after = t >= t0
    tt, xx = t[after] - t0, x[after]

    def cost(eta: float) -> float:
        return float(np.sum((x0 + size * (1.0 - np.exp(-eta * tt)) - xx) ** 2))

    grid = np.exp(np.linspace(math.log(0.05), math.log(50.0), 400))
    best = grid[int(np.argmin([cost(e) for e in grid]))]
    fine = np.linspace(best * 0.97, best * 1.03, 61)
    return float(fine[int(np.argmin([cost(e) for e in fine]))])


def overshoot(x: np.ndarray, x0: float, size: float) -> float:
    """The largest excursion past the commanded value, as a share of the step."""
    past = (x - (x0 + size)) * math.copysign(1.0, size)
    return max(0.0, float(past.max())) / abs(size)
