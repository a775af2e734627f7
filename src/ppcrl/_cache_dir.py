"""Where Numba keeps ppcrl's compiled code: the user's cache folder, never the install tree.

Numba writes its cache beside the sources (the package's ``__pycache__``) unless
``NUMBA_CACHE_DIR`` is set. Before Numba loads, ppcrl sets it to
``$XDG_CACHE_HOME/ppcrl/numba`` (``~/.cache/ppcrl/numba`` when XDG_CACHE_HOME is unset);
a NUMBA_CACHE_DIR the user set is kept. Matplotlib, with no config folder of the user's
(``$XDG_CONFIG_HOME/matplotlib``) to read, would create one; there ppcrl points
MPLCONFIGDIR at matplotlib's own cache folder instead, so nothing is written outside the
cache.
"""

import os
import sys
from pathlib import Path


def cache_root() -> Path:
    """The user's cache folder: $XDG_CACHE_HOME, else ~/.cache."""
    xdg = os.environ.get("XDG_CACHE_HOME")
    return Path(xdg) if xdg and Path(xdg).is_absolute() else Path.home() / ".cache"


def use_user_cache() -> None:
    """Set NUMBA_CACHE_DIR (and, see above, MPLCONFIGDIR) unless set or already loaded."""
    if "NUMBA_CACHE_DIR" not in os.environ and "numba" not in sys.modules:
        os.environ["NUMBA_CACHE_DIR"] = str(cache_root() / "ppcrl" / "numba")
    if "MPLCONFIGDIR" not in os.environ and "matplotlib" not in sys.modules:
        xdg = os.environ.get("XDG_CONFIG_HOME")
        config = Path(xdg) if xdg and Path(xdg).is_absolute() else Path.home() / ".config"
        if not (config / "matplotlib").is_dir():
            os.environ["MPLCONFIGDIR"] = str(cache_root() / "matplotlib")
