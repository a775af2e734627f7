"""RK4 of the follower and leader models against exact straight and constant-turn flight."""

import math

import pytest

from ppcrl.core.plant import follower_rk4, leader_rk4

#: no plant limits: the paper's rates (2)
NONE = (math.inf, math.inf, math.inf)


def _fly_leader(dt: float, t_end: float, rate: float) -> tuple[float, float, float]:
    s = (0.0, 0.0, 100.0, 20.0, 0.3, 0.05)
    for _ in range(round(t_end / dt)):
        s = leader_rk4(*s, 20.0, rate, 0.05, 0.5, 1.0, dt)
    return s[0], s[1], s[2]


def _helix(t: float, rate: float) -> tuple[float, float, float]:
    v, psi0, th = 20.0, 0.3, 0.05
    r = v * math.cos(th) / rate
    return (
        r * (math.sin(psi0 + rate * t) - math.sin(psi0)),
        r * (math.cos(psi0) - math.cos(psi0 + rate * t)),
        100.0 + v * math.sin(th) * t,
    )


def test_constant_turn_is_fourth_order() -> None:
    rate, t_end = 0.2, 20.0
    exact = _helix(t_end, rate)
    errs = []
    for dt in (0.4, 0.2, 0.1):
        got = _fly_leader(dt, t_end, rate)
        errs.append(math.dist(got, exact))
    orders = [math.log2(errs[i] / errs[i + 1]) for i in range(2)]
    assert all(3.8 < o < 4.2 for o in orders), (errs, orders)
    assert math.dist(_fly_leader(0.01, t_end, rate), exact) < 1e-7


def test_straight_flight_is_exact() -> None:
    s = (1.0, 2.0, 3.0, 8.0, 0.7, 0.1)
    for _ in range(1000):
        s = leader_rk4(*s, 8.0, 0.0, 0.1, 0.5, 1.0, 0.01)
    exp = (
        1 + 80 * math.cos(0.1) * math.cos(0.7),
        2 + 80 * math.cos(0.1) * math.sin(0.7),
        3 + 80 * math.sin(0.1),
    )
    assert math.dist(s[:3], exp) < 1e-9


def _fly_follower(dt: float, t_end: float) -> tuple:
    """Speed step v: 8 → 12 m/s on a straight course: v = 12 − 4 e^(−t), x = ∫ v."""
    s = (0.0, 0.0, 0.0, 8.0, 0.0, 0.0)
    for _ in range(round(t_end / dt)):
        s = follower_rk4(*s, 12.0, 0.0, 0.0, 1.0, 10.0, 10.0, dt, *([0.5, -0.2, 0.1] * 3), NONE)
    return s


def test_follower_speed_response_is_fourth_order_with_disturbance() -> None:
    t_end = 4.0
    exact_x = 12 * t_end - 4 * (1 - math.exp(-t_end)) + 0.5 * t_end
    errs = []
    for dt in (0.4, 0.2, 0.1):
        s = _fly_follower(dt, t_end)
        errs.append(abs(s[0] - exact_x))
    orders = [math.log2(errs[i] / errs[i + 1]) for i in range(2)]
    assert all(3.7 < o < 4.3 for o in orders), (errs, orders)
    s = _fly_follower(0.01, t_end)
    assert s[1] == pytest.approx(-0.2 * t_end) and s[2] == pytest.approx(0.1 * t_end)
    assert s[3] == pytest.approx(12 - 4 * math.exp(-t_end), abs=1e-9)


def test_course_error_is_wrapped() -> None:
    """Commanding ψ* = ψ + 2π − 0.1 turns by −0.1 rad, not by almost a full circle."""
    s = (0.0, 0.0, 0.0, 8.0, 0.0, 0.0)
    for _ in range(200):
        s = follower_rk4(*s, 8.0, 2 * math.pi - 0.1, 0.0, 1.0, 10.0, 10.0, 0.01, *([0.0] * 9), NONE)
    assert s[4] == pytest.approx(-0.1, abs=1e-6)


def test_plant_limits_bound_the_rates() -> None:
    """With |v̇| ≤ 1 m/s² a speed step 8 → 12 m/s is a ramp v = 8 + t until η(12 − v) < 1;
    with |ψ̇| ≤ 0.1 rad/s a course step of 1 rad takes 10 s instead of ~0.5."""
    s = (0.0, 0.0, 0.0, 8.0, 0.0, 0.0)
    for _ in range(200):
        s = follower_rk4(*s, 12.0, 1.0, 0.0, 1.0, 10.0, 10.0, 0.01, *([0.0] * 9), (1.0, 0.1, 9.0))
    assert s[3] == pytest.approx(10.0, abs=1e-9) and s[4] == pytest.approx(0.2, abs=1e-9)
    free = (0.0, 0.0, 0.0, 8.0, 0.0, 0.0)
    for _ in range(200):
        free = follower_rk4(*free, 12.0, 1.0, 0.0, 1.0, 10.0, 10.0, 0.01, *([0.0] * 9), NONE)
    assert free[3] > 11.4 and free[4] == pytest.approx(1.0, abs=1e-6)
