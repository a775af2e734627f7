"""The formation control law: PPC error transformation → actor–critic → commands.

Paper law (22), printed:  U = −G_vᵀ (c e + e Ψ̂ ‖φ‖²/(2a²)) − ½ G_vᵀ χ̂_aᵀ φ,
with G_v = diag(ν) G and G = [0₃ₓ₃; diag(η)]. G has zero position rows, so the printed
law never feeds back the position error (notes §2.1). The working design (notes §3) keeps
the structure but applies it to the position errors and turns the result into a velocity
correction U_p (m/s) added to the leader's velocity:

  U_p = −ν ⊙ (c e + e Ψ̂ ‖φ‖²/(2a²) + ½ χ̂_aᵀ φ) + ω ζ̇/ζ          (kind PPC_RL)

The last term is the funnel feed-forward −Γ/ν. NO_RL drops the actor term; NO_PPC uses the
raw error (e = ω, ν = 1, no feed-forward); LITERAL is (22) as printed on the 6-vector
ξ = [ω; Δφ] with a leader feed-forward U = φ_r + U_22. See docs/design.md.
"""

import math

from ppcrl.core import layout as L
from ppcrl.core.frame import wrap
from ppcrl.core.funnel import transform
from ppcrl.core.jit import jit, jit_internal
from ppcrl.core.libm import atan2, sincos
from ppcrl.core.rbf import basis, basis3


@jit_internal
def leader_velocity(lv, lpsi, lth):
    """Inertial velocity (m/s) of a leader state with speed lv, course lpsi, pitch lth."""
    sth, cth = sincos(lth)
    spsi, cpsi = sincos(lpsi)
    return lv * cth * cpsi, lv * cth * spsi, lv * sth


@jit_internal
def velocity_command(
    ux,
    uy,
    uz,
    lvx,
    lvy,
    lvz,
    ch,
    sh,
    lv,
    v,
    psi,
    along_min,
    along_max,
    cross_max,
    vert_max,
    v_min,
    v_max,
    pitch_max,
    speed_gain,
):
    """Saturate U_p in the leader's heading frame and turn V_d = V_r + U_p into (v*, ψ*, θ*).

    (lvx, lvy, lvz): leader velocity, ch, sh = cos, sin of its course ψ_r, lv its speed.
    Along-track the commanded speed stays in [along_min, along_max]·v_r, cross-track and
    vertical corrections within ±cross_max·v_r and ±vert_max·v_r, which keeps V_d from
    pointing backwards (rows ALONG_MIN … PITCH_MAX of P); speed_gain = k_v/η_v is the speed
    overdrive over the nominal speed rate.
    """
    along = ux * ch + uy * sh
    cross = -ux * sh + uy * ch
    along = min(max(along, (along_min - 1.0) * lv), (along_max - 1.0) * lv)
    cmax = cross_max * lv
    cross = min(max(cross, -cmax), cmax)
    vmax = vert_max * lv
    uz = min(max(uz, -vmax), vmax)
    ux = along * ch - cross * sh
    uy = along * sh + cross * ch
    vx = lvx + ux
    vy = lvy + uy
    vz = lvz + uz
    h2 = vx * vx + vy * vy
    speed = math.sqrt(h2 + vz * vz)
    v_d = min(max(speed, v_min), v_max)
    psi_d = atan2(vy, vx)
    th_d = atan2(vz, math.sqrt(h2))  # = asin(vz/‖V_d‖), without a division and a √ more
    th_d = min(max(th_d, -pitch_max), pitch_max)
    v_cmd = v + speed_gain * (v_d - v)
    psi_cmd = psi + wrap(psi_d - psi)
    return v_cmd, psi_cmd, th_d


@jit
def control_literal(w, zeta, leader, v, psi, th, psi_hat, ca, centres, widths, p, i, e, phi, out):
    """Kind LITERAL: law (22) as printed on ξ = [ω; Δφ] with the leader feed-forward."""
    c = p[L.GAIN_C, i]
    a2 = 2.0 * p[L.GAIN_A, i] * p[L.GAIN_A, i]
    rel0 = v - leader[3]
    rel1 = wrap(psi - leader[4])
    rel2 = th - leader[5]
    for k in range(3):
        e[k], _, _ = transform(w[k], zeta[k])
    e[3], nu30, _ = transform(rel0, zeta[0])
    e[4], nu31, _ = transform(rel1, zeta[1])
    e[5], nu32, _ = transform(rel2, zeta[2])
    s = basis(e[:6], centres, widths, phi)
    ee = 0.0
    for k in range(6):
        ee += e[k] * e[k]
    gain = psi_hat * s / a2
    # out = χ̂_aᵀφ on the attitude rows
    for k in range(3):
        acc = 0.0
        for j in range(phi.shape[0]):
            acc += ca[j, k] * phi[j]
        out[k] = acc
    u0 = -p[L.ETA_NOM, i] * nu30 * (c * e[3] + e[3] * gain + 0.5 * out[0])
    u1 = -p[L.ETA_NOM + 1, i] * nu31 * (c * e[4] + e[4] * gain + 0.5 * out[1])
    u2 = -p[L.ETA_NOM + 2, i] * nu32 * (c * e[5] + e[5] * gain + 0.5 * out[2])
    v_cmd = min(max(leader[3] + u0, p[L.V_MIN, i]), p[L.V_MAX, i])
    pmax = p[L.PITCH_MAX, i]
    th_cmd = min(max(leader[5] + u2, -pmax), pmax)
    return v_cmd, leader[4] + u1, th_cmd, s, ee * s / a2


@jit
def control(
    kind, w, zeta, zeta_dot, leader, v, psi, th, psi_hat, ca, centres, widths, p, i, e, phi, out
):
    """Commands for one follower.

    w, zeta, zeta_dot: (3,) measured position error ω (m), funnel ζ and ζ̇.
    leader: (6,) leader state used by the controller (x, y, z, v, ψ, θ).
    ca: (L, 3) actor weights; centres (L, 3|6), widths (L,); p, i: parameter rows, column.
    e (6,), phi (L,), out (3,): scratch filled with the transformed error, basis, actor output.
    Returns (v*, ψ*, θ*, s = ‖φ‖², Ψ̂ drive eᵀe s/(2a²), e-dimension used).
    """
    if kind == L.LITERAL:
        return control_literal(
            w, zeta, leader, v, psi, th, psi_hat, ca, centres, widths, p, i, e, phi, out
        )
    lv = leader[3]
    lvx, lvy, lvz = leader_velocity(lv, leader[4], leader[5])
    sh, ch = sincos(leader[4])
    v_cmd, psi_cmd, th_cmd, s, drive, e[0], e[1], e[2], out[0], out[1], out[2] = control_position(
        kind,
        w[0],
        w[1],
        w[2],
        zeta[0],
        zeta[1],
        zeta[2],
        zeta_dot[0],
        zeta_dot[1],
        zeta_dot[2],
        lvx,
        lvy,
        lvz,
        ch,
        sh,
        lv,
        v,
        psi,
        psi_hat,
        ca[:, :, None],
        0,
        centres,
        widths,
        p,
        i,
        phi,
    )
    return v_cmd, psi_cmd, th_cmd, s, drive


@jit_internal
def control_position(
    kind,
    w0,
    w1,
    w2,
    z0,
    z1,
    z2,
    zd0,
    zd1,
    zd2,
    lvx,
    lvy,
    lvz,
    ch,
    sh,
    lv,
    v,
    psi,
    psi_hat,
    ca,
    col,
    centres,
    widths,
    p,
    i,
    phi,
):
    """The position-error law of kinds PPC_RL, NO_RL and NO_PPC with scalar inputs.

    (w, z, zd): ω, ζ, ζ̇ per axis; (lvx, lvy, lvz) the leader velocity, ch, sh = cos, sin of
    its course, lv its speed; ca (L, 3, N) actor weights, used at column col; phi (L,) is
    filled with the basis.
    Returns (v*, ψ*, θ*, s, Ψ̂ drive, e_x, e_y, e_z, (χ̂_aᵀφ)_x, _y, _z).
    """
    c = p[L.GAIN_C, i]
    inv_a2 = 1.0 / (2.0 * p[L.GAIN_A, i] * p[L.GAIN_A, i])  # 1/(2a²), as the tile kernel
    nu0 = 1.0
    nu1 = 1.0
    nu2 = 1.0
    if kind == L.NO_PPC:
        e0 = w0
        e1 = w1
        e2 = w2
    else:
        e0, nu0, _ = transform(w0, z0)
        e1, nu1, _ = transform(w1, z1)
        e2, nu2, _ = transform(w2, z2)
    s = basis3(e0, e1, e2, centres, widths, phi)
    ee = e0 * e0 + e1 * e1 + e2 * e2
    sa = s * inv_a2  # ‖φ‖²/(2a²)
    gain = c + psi_hat * sa
    o0 = 0.0
    o1 = 0.0
    o2 = 0.0
    if kind != L.NO_RL:
        for j in range(phi.shape[0]):
            o0 += ca[j, 0, col] * phi[j]
            o1 += ca[j, 1, col] * phi[j]
            o2 += ca[j, 2, col] * phi[j]
    ppc = kind != L.NO_PPC
    ux = correction(e0, nu0, gain, o0, w0, zd0, z0, ppc)
    uy = correction(e1, nu1, gain, o1, w1, zd1, z1, ppc)
    uz = correction(e2, nu2, gain, o2, w2, zd2, z2, ppc)
    v_cmd, psi_cmd, th_cmd = velocity_command(
        ux,
        uy,
        uz,
        lvx,
        lvy,
        lvz,
        ch,
        sh,
        lv,
        v,
        psi,
        p[L.ALONG_MIN, i],
        p[L.ALONG_MAX, i],
        p[L.CROSS, i],
        p[L.VERT, i],
        p[L.V_MIN, i],
        p[L.V_MAX, i],
        p[L.PITCH_MAX, i],
        p[L.K_V, i] / p[L.ETA_NOM, i],
    )
    return v_cmd, psi_cmd, th_cmd, s, ee * sa, e0, e1, e2, o0, o1, o2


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
def actuator_limits(v_cmd, psi_cmd, th_cmd, prev_v, prev_psi, prev_th, rate_limited, p, i, dt):
    """Actuator saturation, then (when rate_limited, i.e. after the first step) rate limits
    relative to the previous command (prev_*)."""
    return limits_scalar(
        v_cmd,
        psi_cmd,
        th_cmd,
        prev_v,
        prev_psi,
        prev_th,
        rate_limited,
        p[L.CMD_V_MIN, i],
        p[L.CMD_V_MAX, i],
        p[L.CMD_PITCH_MAX, i],
        p[L.RATE_V, i],
        p[L.RATE_PSI, i],
        p[L.RATE_TH, i],
        dt,
    )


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
    """`actuator_limits` with the limits as scalars (rows CMD_V_MIN … RATE_TH of P)."""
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
