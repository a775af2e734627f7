"""Minimum separation is exact for any formation size: the near-pair lists of the compiled
driver (`ppcrl.core.tile._near_min2`) give what a brute force over the logged positions
gives, bit for bit, dense or sparse, every step or every k steps, with a follower lost."""

import numpy as np
import pytest

import ppcrl


def _brute(res, every: int = 1) -> float:  # type: ignore[no-untyped-def]
    pos = np.stack([res.series(c) for c in ("x", "y", "z")], axis=-1)  # (samples, M, 3)
    best = np.inf
    for k in range(0, pos.shape[0], every):
        p = pos[k][np.isfinite(pos[k, :, 0])]  # the flying followers (a lost one: NaN)
        d2 = ((p[:, None, :] - p[None, :, :]) ** 2).sum(-1)
        d2[np.diag_indices_from(d2)] = np.inf
        best = min(best, float(d2.min()))
    return float(np.sqrt(best))


@pytest.mark.parametrize(
    ("count", "spacing", "every"), [(100, 15.0, 1), (90, 1.5, 1), (70, 6.0, 7), (12, 4.0, 1)]
)
def test_separation_is_exact(count: int, spacing: float, every: int) -> None:
    sc = ppcrl.load_scenario(
        "vee-manoeuvre",
        {
            "followers.pattern.kind": "grid",
            "followers.pattern.count": count,
            "followers.pattern.spacing": spacing,
            "sim.duration": 2.0,
            "sim.separation_every": every,
            "faults.loss": [{"uav": 3, "time_s": 1.0}],
            # 1.5 m slots: steady funnels of 0.2 m keep them ≥ 0.81 m apart (the check)
            "safety.min_separation_m": 0.5,
        },
    )
    res = ppcrl.simulate(sc, log_every=1)
    assert res.metrics["lost_uavs"] == [3]
    assert res.metrics["min_separation_m"] == _brute(res, every)


def test_separation_is_exact_on_a_scattering_formation() -> None:
    # a line behind a north-bound leader has its lanes in reverse x order, and a neighbour
    # chain scatters (docs/formations.md): the near-pair builds take the heap sort
    sc = ppcrl.load_scenario(
        "vee-manoeuvre",
        {
            "followers.pattern.kind": "line",
            "followers.pattern.count": 150,
            "followers.pattern.spacing": 10.0,
            "followers.initial_error_fraction": 0.5,
            "communication.information": "neighbours",
            "communication.graph": "chain",
            "leader.segments": [],
            "disturbance.kind": "none",
            "sim.duration": 20.0,
        },
    )
    res = ppcrl.simulate(sc, log_every=1)
    assert max(u["rmse"] for u in res.metrics["per_uav"]) > 1.0  # it did scatter
    assert res.metrics["min_separation_m"] == _brute(res)
