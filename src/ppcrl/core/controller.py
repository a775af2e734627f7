"""The parts of the formation control law that `ppcrl.core.step` composes
(`_position_law`, `_literal_law`): leader velocity, the correction U_p per axis, the
velocity command and the actuator limits.

Paper law (22), printed:  U = −G_vᵀ (c e + e Ψ̂ ‖φ‖²/(2a²)) − ½ G_vᵀ χ̂_aᵀ φ,
with G_v = diag(ν) G and G = [0₃ₓ₃; diag(η)]. G has zero position rows, so the printed
law never feeds back the position error (notes §2.1). The working design (notes §3) keeps
the structure but applies it to the position errors and turns the result into a velocity
correction U_p (m/s) added to the leader's velocity:

  U_p = −ν ⊙ (c e + e Ψ̂ ‖φ‖²/(2a²) + ½ χ̂_aᵀ φ) + ω ζ̇/ζ          (kind PPC_RL)

The last term is the funnel feed-forward −Γ/ν. NO_RL drops the actor term; NO_PPC uses the
raw error (e = ω, ν = 1, no feed-forward); LITERAL is (22) as printed on the 6-vector
ξ = [ω; Δφ] with a leader feed-forward U = φ_r + U_22 (`ppcrl.core.kinds`). See
docs/design.md.
"""

import math

from ppcrl.core.frame import wrap
from ppcrl.core.jit import jit_internal
from ppcrl.core.libm import atan2, sincos


@jit_internal
def leader_velocity(lv, lpsi, lth):
    """Inertial velocity (m/s) of a leader state with speed lv, course lpsi, pitch lth."""
    sth, cth = sincos(lth)
    spsi, cpsi = sincos(lpsi)
    return lv * cth * cpsi, lv * cth * spsi, lv * sth


@jit_internal
def desired_velocity(
    ux,
    uy,
    uz,
    lvx,
    lvy,
    lvz,
    ch,
    sh,
    lv,
    along_min,
    along_max,
    cross_max,
    vert_max,
    brake_along,
    brake_cross,
    brake_vert,
):
    """V_d = V_r + U_p (m/s) with U_p saturated in the leader's heading frame.

    (lvx, lvy, lvz): leader velocity, ch, sh = cos, sin of its course ψ_r, lv its speed.
    Along-track the commanded speed stays in [along_min, along_max]·v_r, cross-track and
    vertical corrections within ±cross_max·v_r and ±vert_max·v_r, which keeps V_d from
    pointing backwards (rows ALONG_MIN … VERT of P). brake_along, _cross, _vert (m/s; inf:
    none) bound each axis of the correction further (`brake_speed`, the limits-aware law).
    """
    along = ux * ch + uy * sh
    cross = -ux * sh + uy * ch
    along = min(max(along, (along_min - 1.0) * lv), (along_max - 1.0) * lv)
    along = min(max(along, -brake_along), brake_along)
    cmax = cross_max * lv
    cross = min(max(cross, -cmax), cmax)
    cross = min(max(cross, -brake_cross), brake_cross)
    vmax = vert_max * lv
    uz = min(max(uz, -vmax), vmax)
    uz = min(max(uz, -brake_vert), brake_vert)
    ux = along * ch - cross * sh
    uy = along * sh + cross * ch
    return lvx + ux, lvy + uy, lvz + uz


@jit_internal
def velocity_steps(vx, vy, vz, v, psi, v_min, v_max, pitch_max, speed_gain):
    """The command's steps (dv, dψ, θ_d) that `governed` makes (v*, ψ*, θ*) of, for the
    desired velocity V_d = (vx, vy, vz): v_d = ‖V_d‖ in [v_min, v_max], ψ_d its course, θ_d
    its flight-path angle within ±pitch_max; dv = speed_gain (v_d − v) (speed_gain = k_v/η_v,
    the speed overdrive over the nominal rate), dψ = wrap(ψ_d − ψ)."""
    h2 = vx * vx + vy * vy
    speed = math.sqrt(h2 + vz * vz)
    v_d = min(max(speed, v_min), v_max)
    psi_d = atan2(vy, vx)
    th_d = atan2(vz, math.sqrt(h2))  # = asin(vz/‖V_d‖), without a division and a √ more
    th_d = min(max(th_d, -pitch_max), pitch_max)
    return speed_gain * (v_d - v), wrap(psi_d - psi), th_d


@jit_internal
def barrier(vx, vy, vz, n1x, n1y, n1z, b1, n2x, n2y, n2z, b2):
    """V_d projected onto the half-spaces nᵀV ≥ b of the separation filter's two barriers
    (unit normals n, bounds b in m/s; b = −inf: none), one after the other; and whether
    either moved it (docs/safety.md). With both bounds −inf V_d is returned bit for bit."""
    short = b1 - (n1x * vx + n1y * vy + n1z * vz)
    on1 = short > 0.0
    vx = vx + short * n1x if on1 else vx
    vy = vy + short * n1y if on1 else vy
    vz = vz + short * n1z if on1 else vz
    short = b2 - (n2x * vx + n2y * vy + n2z * vz)
    on2 = short > 0.0
    vx = vx + short * n2x if on2 else vx
    vy = vy + short * n2y if on2 else vy
    vz = vz + short * n2z if on2 else vz
    return vx, vy, vz, on1 | on2


@jit_internal
def governed(v, psi, th, dv, dpsi, th_d, gv, gpsi, gth):
    """The command (v*, ψ*, θ*) from the state (v, ψ, θ), the law's steps dv = (k_v/η_v)
    (v_d − v), dψ = wrap(ψ_d − ψ) and its θ_d, limits-aware (`controller.limits`,
    docs/limits.md): |v* − v| ≤ gv, |ψ* − ψ| ≤ gpsi, |θ* − θ| ≤ gth, so that a command
    rate limiter never runs far ahead of the aircraft. With every bound inf the command is
    v + dv, ψ + dψ, θ_d bit for bit (the law without limits)."""
    v_cmd = v + min(max(dv, -gv), gv)
    psi_cmd = psi + min(max(dpsi, -gpsi), gpsi)
    th_cmd = min(max(th_d, th - gth), th + gth)
    return v_cmd, psi_cmd, th_cmd


@jit_internal
def brake_speed(w, k1, k3):
    """The largest closing speed (m/s) from which an error |w| (m) can still be braked to 0
    with deceleration a after a lag τ: √(2 a |w| + (a τ)²) − a τ, the square-root
    controller's bound, as √(k1 |w| + k3²) − k3 with k1 = 2a, k3 = a τ
    (`brake_constants`); k1 = 0, k3 = −inf give inf (no bound) without a select, so that
    the lane loop stays one vector loop."""
    return math.sqrt(k1 * abs(w) + k3 * k3) - k3


def brake_constants(accel: float, lag: float) -> tuple[float, float]:
    """(k1, k3) of `brake_speed` for deceleration `accel` (m/s²; inf: none) and lag (s)."""
    if not math.isfinite(accel):
        return 0.0, -math.inf
    return 2.0 * accel, accel * lag


@jit_internal
def velocity_error_sq(v_cmd, psi_cmd, th_cmd, lvx, lvy, lvz):
    """UᵀU (m²/s²), U = commanded velocity (v*, ψ*, θ*) minus the leader velocity used."""
    sth, cth = sincos(th_cmd)
    spsi, cpsi = sincos(psi_cmd)
    ux = v_cmd * cth * cpsi - lvx
    uy = v_cmd * cth * spsi - lvy
    uz = v_cmd * sth - lvz
    return ux * ux + uy * uy + uz * uz


@jit_internal
def correction(e, nu, gain, o, w, zd, z, ppc):
    """One axis of U_p: −ν (gain·e + ½(χ̂_aᵀφ)) plus, with PPC, the feed-forward ω ζ̇/ζ."""
    u = -nu * (gain * e + 0.5 * o)
    return u + w * zd * (1.0 / z) if ppc else u  # 1/ζ: shared with `transform`


@jit_internal
def limits_scalar(
    v_cmd,
    psi_cmd,
    th_cmd,
    prev_v,
    prev_psi,
    prev_th,
    rate_limited,
    v_lo,
    v_hi,
    pitch_max,
    rate_v,
    rate_psi,
    rate_th,
    dt,
):
    """Actuator saturation, then (when rate_limited, i.e. after the first step) rate limits
    relative to the previous command (prev_*); limits as scalars (rows CMD_V_MIN … RATE_TH
    of P)."""
    v_cmd = min(max(v_cmd, v_lo), v_hi)
    th_cmd = min(max(th_cmd, -pitch_max), pitch_max)
    if rate_limited:
        lim = rate_v * dt
        v_cmd = prev_v + min(max(v_cmd - prev_v, -lim), lim)
        lim = rate_psi * dt
        psi_cmd = prev_psi + min(max(wrap(psi_cmd - prev_psi), -lim), lim)
        lim = rate_th * dt
        th_cmd = prev_th + min(max(th_cmd - prev_th, -lim), lim)
    return v_cmd, psi_cmd, th_cmd
