"""The figures and 3-D views of a run, drawn by a child forked before the run is loaded.

`start()` forks it (`ppcrl.forked.Standby`): while this process loads the scenario and
simulates, the child imports matplotlib and what a Result is made of and renders a first
figure; handed (Result, folder) by `Standby.give`, it draws figures/ and the 3-D views
into the folder, sharing them with a child of its own, while this process writes the
time series and the Tacview file. Two cores are busy from the first second of a run, and
the drawing starts warm. Off Linux everything runs in this process at `join()`.

What is written does not depend on which process drew it (tests/test_forked.py).
"""

from pathlib import Path
from typing import Any

from ppcrl.forked import CAN_FORK, Job, Standby

#: drawn, with the 3-D views, by the drawer's own child (balanced against the rest)
SECOND = ("fig6_costs", "fig7_adaptive")


def _ready() -> None:
    """Import what the payload unpickles into and what draws it; render a first figure."""
    import ppcrl.engine.resolved
    import ppcrl.result
    import ppcrl.scenario.schema
    import ppcrl.viewer
    import ppcrl.views3d
    import ppcrl.writers  # noqa: F401  (imported here, in the waiting time)
    from ppcrl.figures import warm_up

    warm_up()


def draw(res: Any, folder: Path) -> None:
    """figures/<stem>.png for every paper-style figure and the 3-D views into folder, by
    this process and one forked child."""
    from ppcrl.figures import FIGURES, save_figures
    from ppcrl.writers import write_views

    def second() -> None:
        save_figures(res, folder / "figures", SECOND)
        write_views(res, folder)

    job = Job(second)
    try:
        save_figures(res, folder / "figures", [f for f in FIGURES if f not in SECOND])
    except BaseException:
        job.cancel()
        raise
    job.join()


def _work(payload: tuple[Any, Path]) -> None:
    draw(*payload)


def start(fork: bool = CAN_FORK) -> Standby:
    """The drawer, forked now (see the module); give it (res, folder), then join()."""
    return Standby(_ready, _work, fork)
