"""Exception hierarchy: every domain error is also a built-in, so callers can catch either.

The CLI maps them to exit codes at its edge: ScenarioError (bad input) → 2,
a diverged run → 3, CampaignIncomplete → 5.
"""


class PpcrlError(Exception):
    """Base class of every error raised by ppcrl on purpose."""


def printable(text: str) -> str:
    """`text` with every control or non-printable character written as an escape (\\x1b),
    so user text never spans two lines or drives the terminal."""
    return "".join(c if c.isprintable() else ascii(c)[1:-1] for c in str(text))


class ScenarioError(PpcrlError, ValueError):
    """Invalid scenario, override or option. ``str(err)`` is one line: 'field: rule'.

    Parameters
    ----------
    field : str
        The field, option or file at fault (e.g. 'funnel.rho', '--out').
    rule : str
        The rule it breaks, as a reader should see it.
    """

    def __init__(self, field: str, rule: str) -> None:
        self.field = printable(field)
        self.rule = printable(rule)
        super().__init__(f"{self.field}: {self.rule}")


class InfeasibleFunnel(ScenarioError):
    """The plant's limits cannot meet the funnel from these initial errors
    (`ppcrl.engine.limits.check`); it depends on the drawn errors, so a campaign rejects
    the run, not the campaign."""


class CampaignIncomplete(PpcrlError, RuntimeError):
    """A campaign ended with chunks not finished (the CLI exits 5)."""

    def __init__(self, finished: int, chunks: int, summary: dict) -> None:
        self.finished = finished
        self.chunks = chunks
        self.summary = summary
        super().__init__(f"incomplete: {finished} of {chunks} chunks")


class DivergenceError(PpcrlError, ArithmeticError):
    """The closed loop turned non-finite (reported in metrics as ``diverged``)."""
