"""The inner loop that flies a 6-DOF aircraft along the formation controller's commands.

The controller's model (eqs. 1–2) is a first-order hold of airspeed v, air course ψ and
flight-path angle θ. The autopilot makes the aircraft follow that model: each channel has a
reference x_ref, ẋ_ref = η_ap (x* − x_ref), and feeds back the aircraft's x against it:

- speed by throttle: δt = δt₀ + k_v (v_ref − v) + k_vi ∫(v_ref − v) + a_ref m / (∂T/∂δt),
  the integral held while the throttle is saturated in the error's direction;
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

from ppcrl.plants import kernels


@dataclass(frozen=True)
class Gains:
    """Gains of the Aerosonde's inner loop (SI, angles in rad)."""

    eta: tuple[float, float, float] = (2.0, 2.0, 3.0)  # reference rates η_ap (1/s)
    k_v: float = 0.05  # throttle per m/s
    k_vi: float = 0.02  # throttle per m
    k_psi: float = 2.0  # course error → turn rate (1/s)
    k_phi: float = 1.0  # aileron per rad of bank
    k_p: float = 0.1  # aileron per rad/s of roll rate
    k_gamma: float = 2.5  # pitch attitude per rad of flight-path error
    k_gamma_i: float = 0.5  # per rad·s
    k_theta: float = 2.0  # elevator per rad of pitch attitude
    k_q: float = 0.5  # elevator per rad/s of pitch rate
    k_r: float = 0.2  # rudder per rad/s of yaw rate
    thrust_slope: float = 40.0  # ∂(T/m)/∂δt near cruise (m/s² per unit throttle)


class InnerLoop:
    """The autopilot of m aircraft: `start` from their trim, then `surfaces` each step
    (compiled: `ppcrl.plants.kernels.autopilot`)."""

    def __init__(self, gains: Gains, bank_max: float) -> None:
        self.bank_max = bank_max
        self._gains = (
            *gains.eta,
            gains.k_v,
            gains.k_vi,
            gains.k_psi,
            gains.k_phi,
            gains.k_p,
            gains.k_gamma,
            gains.k_gamma_i,
            gains.k_theta,
            gains.k_q,
            gains.k_r,
            gains.thrust_slope,
        )

    def start(self, air: np.ndarray, trim: dict[str, np.ndarray]) -> None:
        """References at the aircraft's air-relative (v, ψ, γ) (3, m), integrators empty;
        trim (m,) arrays throttle, elevator, theta, gamma."""
        self.ref = np.array(air, dtype=float)
        self.integ = np.zeros((2, self.ref.shape[1]))
        self.trim = np.vstack([trim["throttle"], trim["elevator"], trim["theta"], trim["gamma"]])

    def surfaces(
        self,
        col: np.ndarray,
        cmd: np.ndarray,
        air: np.ndarray,
        att: np.ndarray,
        rates: np.ndarray,
        dt: float,
    ) -> np.ndarray:
        """(4, n) throttle, elevator, aileron, rudder for the next step of the aircraft
        `col` (n,) (indices into the arrays `start` took) from the command cmd (3, n) =
        (v*, ψ*, θ*), their air-relative (v, ψ, γ) air (3, n), attitude att (3, n) = (φ,
        θ, heading) and body rates (3, n) = (p, q, r) (rad, rad/s)."""
        out = np.empty((4, col.shape[0]))
        kernels.autopilot(
            col,
            cmd,
            air,
            att,
            rates,
            dt,
            self.ref,
            self.integ,
            self.trim,
            self._gains,
            self.bank_max,
            out,
        )
        return out


def bank_limit(deg: float) -> float:
    """The autopilot's bank limit (rad) from `plant.bank_max_deg` (inf: 45°)."""
    return math.radians(45.0 if not math.isfinite(deg) else deg)
