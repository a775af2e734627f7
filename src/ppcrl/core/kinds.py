"""The controller variants, declared once: the schema, the campaign spec, the CLI and the
engine all read this table.

The position-error law (`ppcrl.core.step._position_law`) takes two numbers per variant:
whether the funnel transformation is on and the gain on its actor term (1 for the full
law, 0 to drop it). A new variant of that law is one row of `TABLE` and its name in
`ControllerKind`. The literal law (22) as printed is a law of its own, compiled into its
own engine variant (`ppcrl.core.variants`). A controller written in Python (the
receding-horizon NMPC, `ppcrl.optimal.mpc`) is a kind in `EXTERNAL`: its law reads the
command (v*, ψ*, θ*) from the record rows EXT that the controller fills before each control
phase, so the limits, U, V, the metrics and the log are the engine's as for every kind.
"""

from typing import Literal

#: (name, funnel transformation on (1.0/0.0), actor-term gain), in engine-code order
TABLE = (
    ("ppc-rl", 1.0, 1.0),
    ("no-rl", 1.0, 0.0),
    ("no-ppc", 0.0, 1.0),
    ("literal", 1.0, 1.0),  # its own law: the two numbers are not used
    ("mpc", 1.0, 0.0),  # the command from a Python controller; e (and V) the transform's
)

#: the kinds whose command a controller written in Python computes (`ppcrl.optimal.mpc`)
EXTERNAL = ("mpc",)

#: name → engine code (per agent, row KIND of IP), in the order help texts list them
KINDS = {name: code for code, (name, _, _) in enumerate(TABLE)}
PPC_RL, NO_RL, NO_PPC, LITERAL, MPC = (
    KINDS[n] for n in ("ppc-rl", "no-rl", "no-ppc", "literal", "mpc")
)

#: per engine code: funnel transformation on, actor-term gain (tuples: constants in Numba)
PPC_ON = tuple(ppc for _, ppc, _ in TABLE)
ACTOR_GAIN = tuple(gain for _, _, gain in TABLE)

#: the type of a variant's name in the scenario and campaign schemas (TABLE's names; a
#: test checks that they agree)
ControllerKind = Literal["ppc-rl", "no-rl", "no-ppc", "literal", "mpc"]

#: one line naming every variant (CLI help)
KIND_HELP = " | ".join(KINDS)
