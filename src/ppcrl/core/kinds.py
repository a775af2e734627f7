"""The controller variants, declared once: the schema, the campaign spec, the CLI and the
engine all read this table.

Each variant is a law the step knows (`ppcrl.core.step`): the three position-error laws
differ only in two per-agent switches (PPC on, RL on), the literal law (22) as printed is
a controller of its own, compiled into its own engine variant.
"""

from typing import Literal

#: engine code of each variant (per agent, row KIND of IP)
PPC_RL, NO_RL, NO_PPC, LITERAL = 0, 1, 2, 3

#: name → engine code, in the order help texts list them
KINDS = {"ppc-rl": PPC_RL, "no-rl": NO_RL, "no-ppc": NO_PPC, "literal": LITERAL}

#: the type of a variant's name in the scenario and campaign schemas (the names of KINDS)
ControllerKind = Literal["ppc-rl", "no-rl", "no-ppc", "literal"]

#: one line naming every variant (CLI help)
KIND_HELP = " | ".join(KINDS)

#: per variant: (PPC on, RL on) for the position-error law; None for a law of its own
SWITCHES: dict[int, tuple[bool, bool] | None] = {
    PPC_RL: (True, True),
    NO_RL: (True, False),
    NO_PPC: (False, True),
    LITERAL: None,
}
