"""The velocity command's angles and `wrap`, as rewritten with fewer divisions."""

import math

import numpy as np
import pytest

from ppcrl.bench.pure import pure
from ppcrl.core.controller import velocity_command
from ppcrl.core.frame import wrap

RNG = np.random.default_rng(7)


def test_commanded_pitch_is_asin_of_the_climb_ratio_and_course_is_atan2() -> None:
    command = pure(velocity_command, exact=True)  # the engine's bits, interpreted
    for _ in range(200):
        ux, uy, uz = RNG.uniform(-20.0, 20.0, 3)
        lv = RNG.uniform(15.0, 30.0)
        lpsi = RNG.uniform(-math.pi, math.pi)
        lvx, lvy, lvz = lv * math.cos(lpsi), lv * math.sin(lpsi), RNG.uniform(-3.0, 3.0)
        # limits wide open: V_d = V_r + U_p exactly
        v, psi, th = command(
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
        )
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
