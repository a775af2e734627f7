"""Follower and virtual-leader models, eqs. (1)–(3), and their RK4 steps with held inputs.

Follower state (x, y, z, v, ψ, θ) in the frame of `ppcrl.core.frame`:
  ẋ = v cosψ cosθ + d_x,  ẏ = v sinψ cosθ + d_y,  ż = v sinθ + d_z          (1)
  v̇ = η_v (v* − v),  ψ̇ = η_ψ wrap(ψ* − ψ),  θ̇ = η_θ (θ* − θ)               (2)
each rate clipped to the plant's limit when one is set (`plant.*`: |v̇| ≤ a_max,
|ψ̇| ≤ g tan φ_max / v, |θ̇| ≤ θ̇_max; not in the paper, docs/limits.md).
η = nominal + Δη are rates in 1/s; d (m/s) is the additive disturbance l(t) plus wind.
Leader (3), with the printed x-row typo (sinθ_r for cosθ_r) fixed:
  ṙ = v_r (cosθ_r cosψ_r, cosθ_r sinψ_r, sinθ_r),
  v̇_r = k_v (v_tgt − v_r),  ψ̇_r = ω_tgt,  θ̇_r = k_θ (θ_tgt − θ_r)   (segment targets).
Both are integrated by classical RK4 over one step dt with the command held (zero-order
hold); the disturbance is sampled at t, t + dt/2 and t + dt.
"""

from ppcrl.core.frame import wrap
from ppcrl.core.jit import jit_inline
from ppcrl.core.libm import sincos


@jit_inline
def follower_rhs(v, psi, th, vc, pc, tc, ev, ep, et, limits):
    """(ẋ, ẏ, ż, v̇, ψ̇, θ̇) without disturbance for command (vc, pc, tc) and rates η;
    limits = (|v̇|, |ψ̇|, |θ̇|) bounds (m/s², rad/s, rad/s; inf: none, the rates as (2)
    bit for bit)."""
    sth, cth = sincos(th)
    spsi, cpsi = sincos(psi)
    amax, rmax, qmax = limits
    return (
        v * cpsi * cth,
        v * spsi * cth,
        v * sth,
        min(max(ev * (vc - v), -amax), amax),
        min(max(ep * wrap(pc - psi), -rmax), rmax),
        min(max(et * (tc - th), -qmax), qmax),
    )


@jit_inline
def follower_rk4(
    x,
    y,
    z,
    v,
    psi,
    th,
    vc,
    pc,
    tc,
    ev,
    ep,
    et,
    dt,
    d0x,
    d0y,
    d0z,
    dmx,
    dmy,
    dmz,
    d1x,
    d1y,
    d1z,
    limits,
):
    """One RK4 step of (1)–(2); d0, dm, d1 are the disturbance at t, t + dt/2, t + dt;
    limits = (|v̇|, |ψ̇|, |θ̇|) bounds held over the step (`follower_rhs`)."""
    h = 0.5 * dt
    a0, a1, a2, a3, a4, a5 = follower_rhs(v, psi, th, vc, pc, tc, ev, ep, et, limits)
    b0, b1, b2, b3, b4, b5 = follower_rhs(
        v + h * a3, psi + h * a4, th + h * a5, vc, pc, tc, ev, ep, et, limits
    )
    c0, c1, c2, c3, c4, c5 = follower_rhs(
        v + h * b3, psi + h * b4, th + h * b5, vc, pc, tc, ev, ep, et, limits
    )
    e0, e1, e2, e3, e4, e5 = follower_rhs(
        v + dt * c3, psi + dt * c4, th + dt * c5, vc, pc, tc, ev, ep, et, limits
    )
    w = dt / 6.0
    return (
        x + w * (a0 + d0x + 2.0 * (b0 + c0 + 2.0 * dmx) + e0 + d1x),
        y + w * (a1 + d0y + 2.0 * (b1 + c1 + 2.0 * dmy) + e1 + d1y),
        z + w * (a2 + d0z + 2.0 * (b2 + c2 + 2.0 * dmz) + e2 + d1z),
        v + w * (a3 + 2.0 * (b3 + c3) + e3),
        psi + w * (a4 + 2.0 * (b4 + c4) + e4),
        th + w * (a5 + 2.0 * (b5 + c5) + e5),
    )


@jit_inline
def leader_rhs(v, psi, th, v_tgt, rate, th_tgt, kv, kth):
    """(ṙ_x, ṙ_y, ṙ_z, v̇_r, ψ̇_r, θ̇_r) of the virtual leader, eq. (3)."""
    sth, cth = sincos(th)
    spsi, cpsi = sincos(psi)
    return (
        v * cth * cpsi,
        v * cth * spsi,
        v * sth,
        kv * (v_tgt - v),
        rate,
        kth * (th_tgt - th),
    )


@jit_inline
def leader_rk4(x, y, z, v, psi, th, v_tgt, rate, th_tgt, kv, kth, dt):
    """One RK4 step of the leader with its segment targets held."""
    h = 0.5 * dt
    a0, a1, a2, a3, a4, a5 = leader_rhs(v, psi, th, v_tgt, rate, th_tgt, kv, kth)
    b0, b1, b2, b3, b4, b5 = leader_rhs(
        v + h * a3, psi + h * a4, th + h * a5, v_tgt, rate, th_tgt, kv, kth
    )
    c0, c1, c2, c3, c4, c5 = leader_rhs(
        v + h * b3, psi + h * b4, th + h * b5, v_tgt, rate, th_tgt, kv, kth
    )
    e0, e1, e2, e3, e4, e5 = leader_rhs(
        v + dt * c3, psi + dt * c4, th + dt * c5, v_tgt, rate, th_tgt, kv, kth
    )
    w = dt / 6.0
    return (
        x + w * (a0 + 2.0 * (b0 + c0) + e0),
        y + w * (a1 + 2.0 * (b1 + c1) + e1),
        z + w * (a2 + 2.0 * (b2 + c2) + e2),
        v + w * (a3 + 2.0 * (b3 + c3) + e3),
        psi + w * (a4 + 2.0 * (b4 + c4) + e4),
        th + w * (a5 + 2.0 * (b5 + c5) + e5),
    )
