"""How the autopilot drives each aircraft's JSBSim model: its command and surface
properties, its trim, and its gains (`ppcrl.plants.autopilot.Gains`).

Two interfaces: the package's Aerosonde, written for ppcrl with commands in radians and a
propeller force (trimmed by Newton's method on JSBSim's accelerations), and the jsbsim
wheel's aircraft, whose flight controls take normalized commands (−1 … 1; the throttle
0 … 1) and whose engines JSBSim's own trim spins up. The sign conventions match: a
positive elevator command pitches the nose down, aileron rolls right, rudder yaws left
(measured on J3Cub; the Aerosonde file states its own). Gains are per aircraft: the
wheel's are tuned on J3Cub (docs/plants.md gives both aircraft's step responses).
"""

import math
from dataclasses import dataclass, field
from typing import Literal

from ppcrl.plants.autopilot import Gains


@dataclass(frozen=True)
class Interface:
    """One aircraft's command properties (throttle, elevator, aileron, rudder), the
    properties its surfaces report (logged under those names), how it is trimmed, whether
    it has engines to start, the angle of attack past which it counts as stalled (rad),
    and the autopilot's gains."""

    commands: tuple[str, str, str, str]
    positions: tuple[str, str, str, str]
    trim: Literal["newton", "jsbsim"]
    engines: bool
    stall_alpha: float
    gains: Gains = field(default_factory=Gains)


AEROSONDE = Interface(
    commands=(
        "fcs/throttle-cmd",
        "fcs/elevator-cmd-rad",
        "fcs/aileron-cmd-rad",
        "fcs/rudder-cmd-rad",
    ),
    positions=(
        "fcs/throttle-pos",
        "fcs/elevator-pos-rad",
        "fcs/aileron-pos-rad",
        "fcs/rudder-pos-rad",
    ),
    trim="newton",
    engines=False,
    stall_alpha=0.4712,  # α₀ of the book's lift blending
)

WHEEL = Interface(
    commands=(
        "fcs/throttle-cmd-norm",
        "fcs/elevator-cmd-norm",
        "fcs/aileron-cmd-norm",
        "fcs/rudder-cmd-norm",
    ),
    positions=(
        "fcs/throttle-pos-norm",
        "fcs/elevator-pos-rad",
        "fcs/left-aileron-pos-rad",
        "fcs/rudder-pos-rad",
    ),
    trim="jsbsim",
    engines=True,
    stall_alpha=math.radians(16.0),
    # tuned on J3Cub's step responses (docs/plants.md); commands are normalized, so the
    # surface gains are per unit of command
    gains=Gains(
        k_v=0.3,
        k_vi=0.01,
        thrust_slope=3.0,
        k_psi=1.0,
        k_phi=4.0,
        k_p=1.0,
        k_r=1.0,
        k_theta=4.0,
        k_q=1.0,
        k_gamma_i=1.0,
    ),
)
