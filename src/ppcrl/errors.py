"""Exception hierarchy: every domain error is also a built-in, so callers can catch either.

The CLI maps them to exit codes at its edge: ScenarioError (bad input) → 2,
DivergenceError (non-finite state) → 3.
"""


class PpcrlError(Exception):
    """Base class of every error raised by ppcrl on purpose."""


class ScenarioError(PpcrlError, ValueError):
    """Invalid scenario, override or option. ``str(err)`` is one line: 'field: rule'."""

    def __init__(self, field: str, rule: str) -> None:
        self.field = field
        self.rule = rule
        super().__init__(f"{field}: {rule}")


class DivergenceError(PpcrlError, ArithmeticError):
    """The closed loop turned non-finite (reported in metrics as ``diverged``)."""
