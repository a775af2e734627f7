"""The JSBSim plant's per-step arithmetic, compiled: each aircraft's controller state from
its reading, and the autopilot's surfaces (`ppcrl.plants.autopilot` states the laws).
Loops over the aircraft of one step; NumPy's per-call overhead on arrays of four was most
of the plant's time (docs/performance.md)."""

import math

from ppcrl.core.jit import jit
from ppcrl.plants.units import FT, G0

#: WGS84, as pymap3d's default ellipsoid
WGS84_A = 6378137.0
WGS84_F = 1.0 / 298.257223563


@jit
def controller_state(s, wind, cols, o, rot, rows, out):
    """out (6, n) = (north, east, up, v, ψ, γ) of the aircraft `cols` (n,) from their
    readings s (R, n): geodetic → ECEF (WGS84) → the origin's east/north/up by `rot`
    (3, 3) about its ECEF point o (3,); air-relative velocity from ground velocity less
    wind (3, N) (m/s, north/east/up). rows: the reading rows of (lat deg, lon deg, h m,
    vt fps, v-north fps, v-east fps, v-down fps)."""
    e2 = WGS84_F * (2.0 - WGS84_F)
    ilat, ilon, ih, ivt, ivn, ive, ivd = rows
    for j in range(s.shape[1]):
        c = cols[j]
        lat = math.radians(s[ilat, j])
        lon = math.radians(s[ilon, j])
        h = s[ih, j]
        sl, cl = math.sin(lat), math.cos(lat)
        n_rad = WGS84_A / math.sqrt(1.0 - e2 * sl * sl)
        x = (n_rad + h) * cl * math.cos(lon) - o[0]
        y = (n_rad + h) * cl * math.sin(lon) - o[1]
        z = (n_rad * (1.0 - e2) + h) * sl - o[2]
        east = rot[0, 0] * x + rot[0, 1] * y + rot[0, 2] * z
        north = rot[1, 0] * x + rot[1, 1] * y + rot[1, 2] * z
        up = rot[2, 0] * x + rot[2, 1] * y + rot[2, 2] * z
        vt = s[ivt, j] * FT
        vn = s[ivn, j] * FT - wind[0, c]
        ve = s[ive, j] * FT - wind[1, c]
        vu = -s[ivd, j] * FT - wind[2, c]
        ratio = vu / vt if vt > 1e-9 else 0.0
        out[0, j] = north
        out[1, j] = east
        out[2, j] = up
        out[3, j] = vt
        out[4, j] = math.atan2(ve, vn)
        out[5, j] = math.asin(min(1.0, max(-1.0, ratio))) if vt == vt else math.nan


def _wrap(a):
    return a - 2.0 * math.pi * math.floor((a + math.pi) / (2.0 * math.pi))


wrap = jit(_wrap)


@jit
def autopilot(cols, cmd, air, att, rates, dt, ref, integ, trim, gains, bank_max, out):
    """out (4, n) = throttle, elevator, aileron, rudder of the aircraft `cols` (n,) for the
    next step (`ppcrl.plants.autopilot`); cmd (3, n) = (v*, ψ*, θ*), air (3, n) their
    (v, ψ, γ), att (3, n) = (φ, θ, heading), rates (3, n) = (p, q, r); the references
    ref (3, N), integrators integ (2, N) updated in place; trim (4, N) = (throttle,
    elevator, θ₀, γ₀); gains the `Gains` fields in order (a tuple)."""
    ev, ep, eg, k_v, k_vi, k_psi, k_phi, k_p, k_g, k_gi, k_th, k_q, k_r, slope = gains
    for j in range(cols.shape[0]):
        c = cols[j]
        v, psi, gam = air[0, j], air[1, j], air[2, j]
        dv = ev * (cmd[0, j] - ref[0, c])
        dpsi = ep * wrap(cmd[1, j] - ref[1, c])
        dgam = eg * (cmd[2, j] - ref[2, c])
        ref[0, c] += dt * dv
        ref[1, c] = wrap(ref[1, c] + dt * dpsi)
        ref[2, c] += dt * dgam
        e_v = ref[0, c] - v
        held = integ[0, c]
        integ[0, c] = min(10.0, max(-10.0, held + dt * e_v))
        thr = trim[0, c] + k_v * e_v + k_vi * integ[0, c] + dv / slope
        if (thr > 1.0 and e_v > 0.0) or (thr < 0.0 and e_v < 0.0):
            integ[0, c] = held  # anti-windup: no integrating into a saturated throttle
        out[0, j] = min(1.0, max(0.0, thr))
        turn = dpsi + k_psi * wrap(ref[1, c] - psi)
        phi_c = min(bank_max, max(-bank_max, math.atan(v * turn / G0)))
        phi, theta = att[0, j], att[1, j]
        out[2, j] = k_phi * (phi_c - phi) - k_p * rates[0, j]
        e_g = ref[2, c] - gam
        integ[1, c] = min(0.5, max(-0.5, integ[1, c] + dt * e_g))
        theta_c = trim[2, c] + (ref[2, c] - trim[3, c]) + k_g * e_g + k_gi * integ[1, c]
        out[1, j] = trim[1, c] - k_th * (theta_c - theta) + k_q * rates[1, j]
        r_turn = G0 * math.tan(phi) * math.cos(theta) / max(v, 1.0)
        out[3, j] = k_r * (rates[2, j] - r_turn)
