"""The inner loop that flies a 6-DOF aircraft along the formation controller's commands.

The controller's model (eqs. 1–2) is a first-order hold of airspeed v, air course ψ and
flight-path angle θ. The autopilot makes the aircraft follow that model: each channel has a
reference x_ref, ẋ_ref = η_ap (x* − x_ref), and feeds back the aircraft's x against it:

- speed by throttle: δt = δt₀ + k_v (v_ref − v) + k_vi ∫(v_ref − v) + a_ref m / (∂T/∂δt);
- course by a coordinated bank-to-turn loop: φ_c = atan(v (ψ̇_ref + k_ψ (ψ_ref − ψ)) / g)
  within ± `bank_max`, then aileron on bank with roll-rate damping,
  δa = k_φ (φ_c − φ) − k_p p (positive δa rolls right);
- flight-path angle by elevator through the pitch attitude:
  θ_c = θ₀ + γ_ref − γ₀ + k_γ (γ_ref − γ) + k_γi ∫(γ_ref − γ), then
  δe = δe₀ − k_θ (θ_c − θ) + k_q q (positive δe pitches the nose down);
- a yaw damper on rudder against the yaw rate a coordinated turn does not need,
  δr = k_r (r − g tan φ cos θ / v) (positive δr yaws left).

Trim values (δt₀, δe₀, θ₀, γ₀) come from `ppcrl.plants.jsbsim_plant.trim`. Arrays are (m,)
per aircraft; `Gains` documents each gain's unit. docs/plants.md gives the step responses
and the first-order rates fitted to them.
"""

import math
from dataclasses import dataclass

import numpy as np

from ppcrl.plants.units import G0


def wrap(a: np.ndarray) -> np.ndarray:
    """Angles (rad) wrapped to [−π, π), as `ppcrl.core.frame.wrap` does one at a time."""
    return a - 2.0 * math.pi * np.floor((a + math.pi) / (2.0 * math.pi))


@dataclass(frozen=True)
class Gains:
    """Gains of the Aerosonde's inner loop (SI, angles in rad)."""

    eta: tuple[float, float, float] = (1.0, 1.0, 2.0)  # reference rates η_ap (1/s)
    k_v: float = 0.05  # throttle per m/s
    k_vi: float = 0.02  # throttle per m
    k_psi: float = 1.0  # course error → turn rate (1/s)
    k_phi: float = 1.0  # aileron per rad of bank
    k_p: float = 0.1  # aileron per rad/s of roll rate
    k_gamma: float = 1.5  # pitch attitude per rad of flight-path error
    k_gamma_i: float = 0.5  # per rad·s
    k_theta: float = 2.0  # elevator per rad of pitch attitude
    k_q: float = 0.5  # elevator per rad/s of pitch rate
    k_r: float = 0.2  # rudder per rad/s of yaw rate
    thrust_slope: float = 40.0  # ∂(T/m)/∂δt near cruise (m/s² per unit throttle)


class InnerLoop:
    """The autopilot of m aircraft: `start` from their trim, then `surfaces` each step."""

    def __init__(self, gains: Gains, bank_max: float) -> None:
        self.g = gains
        self.bank_max = bank_max

    def start(
        self,
        v: np.ndarray,
        psi: np.ndarray,
        gamma: np.ndarray,
        trim: dict[str, np.ndarray],
    ) -> None:
        """References at the aircraft's state, integrators empty; trim (m,) arrays
        throttle, elevator, theta, gamma."""
        self.v_ref, self.psi_ref, self.gamma_ref = v.copy(), psi.copy(), gamma.copy()
        self.iv = np.zeros_like(v)
        self.igamma = np.zeros_like(v)
        self.trim = trim

    def surfaces(
        self,
        col: np.ndarray,
        cmd: np.ndarray,
        v: np.ndarray,
        psi: np.ndarray,
        gamma: np.ndarray,
        att: np.ndarray,
        rates: np.ndarray,
        dt: float,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Throttle, elevator, aileron, rudder (n,) for the next step of the aircraft
        `col` (n,) (indices into the arrays `start` took) from the command cmd (3, n) =
        (v*, ψ*, θ*), their air-relative v, ψ, γ (n,), attitude att (3, n) = (φ, θ,
        heading) and body rates (3, n) = (p, q, r) (rad, rad/s)."""
        g = self.g
        ev, ep, eg = g.eta
        trim = {k: a[col] for k, a in self.trim.items()}
        # reference models: the first-order holds the controller designed for
        v_ref, psi_ref, gamma_ref = self.v_ref[col], self.psi_ref[col], self.gamma_ref[col]
        dv = ev * (cmd[0] - v_ref)
        dpsi = ep * wrap(cmd[1] - psi_ref)
        dgam = eg * (cmd[2] - gamma_ref)
        v_ref = v_ref + dt * dv
        psi_ref = wrap(psi_ref + dt * dpsi)
        gamma_ref = gamma_ref + dt * dgam
        self.v_ref[col], self.psi_ref[col], self.gamma_ref[col] = v_ref, psi_ref, gamma_ref
        # speed
        e_v = v_ref - v
        iv = np.clip(self.iv[col] + dt * e_v, -10.0, 10.0)
        self.iv[col] = iv
        thr = trim["throttle"] + g.k_v * e_v + g.k_vi * iv + dv / g.thrust_slope
        thr = np.clip(thr, 0.0, 1.0)
        # course: coordinated bank-to-turn
        turn = dpsi + g.k_psi * wrap(psi_ref - psi)
        phi_c = np.clip(np.arctan(v * turn / G0), -self.bank_max, self.bank_max)
        phi, theta = att[0], att[1]
        p, q, r = rates
        ail = g.k_phi * (phi_c - phi) - g.k_p * p
        # flight-path angle through pitch attitude
        e_g = gamma_ref - gamma
        ig = np.clip(self.igamma[col] + dt * e_g, -0.5, 0.5)
        self.igamma[col] = ig
        theta_c = trim["theta"] + (gamma_ref - trim["gamma"]) + g.k_gamma * e_g + g.k_gamma_i * ig
        elev = trim["elevator"] - g.k_theta * (theta_c - theta) + g.k_q * q
        # yaw damper against what a coordinated turn does not need
        r_turn = G0 * np.tan(phi) * np.cos(theta) / np.maximum(v, 1.0)
        rud = g.k_r * (r - r_turn)
        return thr, elev, ail, rud


def bank_limit(deg: float) -> float:
    """The autopilot's bank limit (rad) from `plant.bank_max_deg` (inf: 45°)."""
    return math.radians(45.0 if not math.isfinite(deg) else deg)
