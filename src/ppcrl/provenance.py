"""What ran, recorded with every run folder: version, command, time, host, controller, seed."""

import datetime
import platform
import shlex
import sys
from typing import Any

#: keys of `record()` that differ between two identical runs (left out when comparing)
VOLATILE = ("time_utc", "host", "command")


def record(controller: str, seed: int) -> dict[str, Any]:
    """The provenance block of metrics.json."""
    import numba
    import numpy

    from ppcrl import __version__

    return {
        "ppcrl_version": __version__,
        "controller": controller,
        "seed": seed,
        "command": shlex.join(["ppcrl", *sys.argv[1:]]) if sys.argv else "",
        "time_utc": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "host": platform.node(),
        "python": platform.python_version(),
        "numpy": numpy.__version__,
        "numba": numba.__version__,
    }
