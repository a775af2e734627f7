"""The velocity command's angles and `wrap`, as rewritten with fewer divisions."""

import math

import numpy as np
import pytest

from ppcrl.bench.pure import pure
from ppcrl.core.controller import (
    brake_constants,
    brake_speed,
    desired_velocity,
    governed,
    velocity_steps,
)
from ppcrl.core.frame import wrap

RNG = np.random.default_rng(7)


def test_commanded_pitch_is_asin_of_the_climb_ratio_and_course_is_atan2() -> None:
    desired = pure(desired_velocity, exact=True)  # the engine's bits, interpreted
    steps = pure(velocity_steps, exact=True)

    def command(ux, uy, uz, lvx, lvy, lvz, ch, sh, lv, v, psi, a0, a1, cr, vr, v0, v1, pm, kv, *b):  # type: ignore[no-untyped-def]
        vd = desired(ux, uy, uz, lvx, lvy, lvz, ch, sh, lv, a0, a1, cr, vr, *b)
        return steps(*vd, v, psi, v0, v1, pm, kv)

    for _ in range(200):
        ux, uy, uz = RNG.uniform(-20.0, 20.0, 3)
        lv = RNG.uniform(15.0, 30.0)
        lpsi = RNG.uniform(-math.pi, math.pi)
        lvx, lvy, lvz = lv * math.cos(lpsi), lv * math.sin(lpsi), RNG.uniform(-3.0, 3.0)
        # limits wide open: V_d = V_r + U_p exactly
        dv, dpsi, th = command(
            ux,
            uy,
            uz,
            lvx,
            lvy,
            lvz,
            math.cos(lpsi),
            math.sin(lpsi),
            lv,
            20.0,
            0.3,
            -1e9,
            1e9,
            1e9,
            1e9,
            0.0,
            1e9,
            10.0,
            1.0,
            math.inf,  # no braking bounds
            math.inf,
            math.inf,
        )
        v, psi = 20.0 + dv, 0.3 + dpsi  # speed gain 1: v* = v_d
        vx, vy, vz = lvx + ux, lvy + uy, lvz + uz
        speed = math.sqrt(vx * vx + vy * vy + vz * vz)
        assert v == pytest.approx(speed, rel=1e-14)  # U_p goes through the leader frame and back
        assert th == pytest.approx(math.asin(vz / speed), abs=1e-14)
        assert wrap.py_func(psi - math.atan2(vy, vx)) == pytest.approx(0.0, abs=1e-14)


def test_wrap_lands_in_minus_pi_to_pi_and_keeps_the_angle() -> None:
    for k in range(-50, 51):
        for d in (-1e-12, 0.0, 1e-12, 1.0, -2.5):
            a = k * 2.0 * math.pi + d
            w = wrap.py_func(a)
            assert -math.pi <= w < math.pi
            assert math.cos(w) == pytest.approx(math.cos(a), abs=1e-12)
            assert math.sin(w) == pytest.approx(math.sin(a), abs=1e-12)


def test_the_limits_aware_command_keeps_its_bounds_and_is_the_plain_one_without() -> None:
    gov = pure(governed, exact=True)
    inf = math.inf
    for _ in range(200):
        v, psi, th = RNG.uniform(5.0, 30.0), RNG.uniform(-3.0, 3.0), RNG.uniform(-0.3, 0.3)
        dv, dpsi, th_d = RNG.uniform(-20.0, 20.0), RNG.uniform(-3.0, 3.0), RNG.uniform(-0.5, 0.5)
        assert gov(v, psi, th, dv, dpsi, th_d, inf, inf, inf) == (v + dv, psi + dpsi, th_d)
        gv, gpsi, gth = 0.4, 0.05, 0.02
        vc, pc, tc = gov(v, psi, th, dv, dpsi, th_d, gv, gpsi, gth)
        assert abs(vc - v) <= gv + 1e-12 and abs(tc - th) <= gth + 1e-12
        assert abs(pc - psi) <= gpsi + 1e-12
        # inside the bounds the command is the plain one
        assert gov(v, psi, th, 0.1 * gv, 0.0, th, gv, gpsi, gth) == (v + 0.1 * gv, psi, th)


def test_the_braking_bound_stops_at_zero_error() -> None:
    """From the bound's speed u(w) at error w, decelerating at a after the lag τ stops
    within w: u τ + u²/(2a) = w; with no limit (a = inf) the bound is inf."""
    brake = pure(brake_speed, exact=True)
    for w, a, tau in ((5.0, 2.0, 0.2), (0.3, 1.0, 1.0), (40.0, 6.9, 0.1), (0.0, 2.0, 0.2)):
        k = brake_constants(a, tau)
        u = brake(w, *k)
        assert u * tau + u * u / (2 * a) == pytest.approx(w, abs=1e-12)
        assert brake(-w, *k) == u
    assert brake(3.0, *brake_constants(math.inf, 0.2)) == math.inf
