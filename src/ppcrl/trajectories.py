"""What both 3-D views take, checked and thinned, and their colours and title.

``t`` (T,) seconds, ``positions`` (T, M, 3) local metres with columns north, east, up, and
``names`` (M strings); ``leader_index`` picks the leader (usually the virtual leader). A
follower that is not flying at a sample (lost) has NaN for all three coordinates there; the
leader is always present and nothing may be infinite. Above ``max_uavs`` followers an evenly
spaced subset is drawn and the title says so.
"""

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

MAX_LEGEND_UAVS = 12
"""Above this many drawn UAVs the legend lists no individual followers."""


def prepare(
    t: npt.ArrayLike,
    positions: npt.ArrayLike,
    names: Sequence[str],
    leader_index: int,
    max_uavs: int,
) -> tuple[np.ndarray, np.ndarray, int, list[int], int]:
    """Validate; return t, positions, leader, drawn follower indices, total follower count."""
    tt = np.asarray(t, dtype=float)
    pos = np.asarray(positions, dtype=float)
    if tt.ndim != 1 or tt.size == 0:
        raise ValueError(f"t must be a non-empty 1-D array of seconds, got shape {tt.shape}")
    if pos.ndim != 3 or pos.shape[0] != tt.size or pos.shape[2] != 3 or pos.shape[1] == 0:
        raise ValueError(f"positions must have shape (T={tt.size}, M, 3), got {pos.shape}")
    m = pos.shape[1]
    if len(names) != m:
        raise ValueError(f"names must hold M={m} strings, got {len(names)}")
    if not np.all(np.isfinite(tt)):
        raise ValueError("t must be finite (found NaN or inf)")
    if not 0 <= leader_index < m:
        raise ValueError(f"leader_index must be in [0, {m}), got {leader_index}")
    absent = np.isnan(pos).all(axis=2)
    if np.isinf(pos).any() or (np.isnan(pos).any(axis=2) & ~absent).any():
        raise ValueError("positions must be finite, or NaN on all three axes where a UAV is absent")
    if absent[:, leader_index].any() or absent.all(axis=0).any():
        raise ValueError("the leader must be present at every sample and each UAV at one at least")
    if max_uavs < 1:
        raise ValueError(f"max_uavs must be at least 1, got {max_uavs}")
    followers = [j for j in range(m) if j != leader_index]
    shown = [followers[i] for i in even_indices(len(followers), max_uavs)]
    return tt, pos, leader_index, shown, len(followers)


def even_indices(n: int, k: int) -> np.ndarray:
    """Up to ``k`` evenly spaced indices into ``range(n)``, first and last included."""
    if n <= k:
        return np.arange(n)
    return np.unique(np.round(np.linspace(0, n - 1, k)).astype(int))


def palette(n: int) -> list[tuple[float, float, float, float]]:
    """n RGBA colours: matplotlib's tab10 up to 10, else evenly along turbo."""
    from matplotlib import colormaps

    if n <= 10:
        return [colormaps["tab10"](i) for i in range(n)]
    return [colormaps["turbo"](x) for x in np.linspace(0.05, 0.95, n)]


def title(n_followers: int, n_shown: int) -> str:
    """The views' title: how many followers, and how many are drawn when thinned."""
    title = f"Formation trajectories: leader + {n_followers} followers"
    if n_shown < n_followers:
        title += f" (showing {n_shown} of {n_followers}, evenly thinned)"
    return title
