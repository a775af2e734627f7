"""Neighbour information over a communication graph (docs/design.md, 17; the paper's Fig. 1)."""

import numpy as np
import pytest
from typer.testing import CliRunner

import ppcrl
from ppcrl.cli import app
from ppcrl.engine import graph
from ppcrl.errors import ScenarioError

NB = {"communication.information": "neighbours", "sim.duration": 20.0}
#: ppcrl's reading of Fig. 1 (scenarios/paper.toml): [from, to], 0 the leader
FIG1 = [[0, 1], [1, 2], [1, 3], [2, 3], [3, 4]]


def _run(unset: tuple[str, ...] = (), **over: object) -> ppcrl.Result:
    return ppcrl.simulate(ppcrl.load_scenario("paper", {**NB, **over}, unset=unset))


@pytest.fixture(scope="module")
def fig1() -> ppcrl.Result:
    return _run()


def _controller_error(r: ppcrl.Result, k: int, edges: list[list[int]], lag: int = 0) -> np.ndarray:
    """(M, 3) the consensus error at sample k from the logged positions: own at k, the
    in-neighbours' (and the leader's) at k − lag, each less its slot."""
    off = r.resolved.offsets
    own = np.stack([r.series(c)[k] for c in "xyz"], axis=-1)
    them = np.stack([r.series(c)[k - lag] for c in "xyz"], axis=-1)
    lead = np.array([r.leader(c)[k - lag] for c in "xyz"])
    out = np.empty_like(own)
    for i in range(own.shape[0]):
        refs = [lead if a == 0 else them[a - 1] - off[a - 1] for a, b in edges if b == i + 1]
        out[i] = own[i] - np.mean(refs, axis=0) - off[i]
    return out


def _transform(w: np.ndarray, zeta: np.ndarray) -> np.ndarray:
    q = w / zeta
    return np.log((1 + q) / (1 - q))


def test_paper_with_fig1_graph_holds_the_funnel(fig1: ppcrl.Result) -> None:
    m = fig1.metrics
    assert not m["diverged"] and m["funnel_violations"] == 0
    assert m["max_funnel_ratio"] < 1 and m["max_funnel_ratio_measured"] < 1
    # the graph changes the run: UAV 4 hears UAV 3, not the leader
    lead = ppcrl.simulate(ppcrl.load_scenario("paper", {"sim.duration": 20.0}))
    assert fig1.metrics["per_uav"][3]["rmse"] != lead.metrics["per_uav"][3]["rmse"]


@pytest.mark.parametrize("k", [0, 150, 1000])
def test_the_controller_sees_the_consensus_error(fig1: ppcrl.Result, k: int) -> None:
    w = _controller_error(fig1, k, FIG1)
    zeta = np.stack([fig1.series(f"zeta_{c}")[k] for c in "xyz"], axis=-1)
    e = np.stack([fig1.series(f"e_{c}")[k] for c in "xyz"], axis=-1)
    assert np.allclose(e, _transform(w, zeta), rtol=1e-9, atol=1e-9)


def test_an_edge_delay_delivers_older_states() -> None:
    r = _run(**{"link.delay_s": 0.05})  # 5 steps on every edge
    for k in (200, 700):
        w = _controller_error(r, k, FIG1, lag=5)
        zeta = np.stack([r.series(f"zeta_{c}")[k] for c in "xyz"], axis=-1)
        e = np.stack([r.series(f"e_{c}")[k] for c in "xyz"], axis=-1)
        assert np.allclose(e, _transform(w, zeta), rtol=1e-9, atol=1e-9)
        assert not np.allclose(w, _controller_error(r, k, FIG1), atol=1e-6)


def test_a_star_graph_is_leader_information() -> None:
    star = _run(unset=("communication.edges",))
    lead = ppcrl.simulate(ppcrl.load_scenario("paper", {"sim.duration": 20.0}))
    for a, b in zip(star.metrics["per_uav"], lead.metrics["per_uav"], strict=True):
        assert a["rmse"] == pytest.approx(b["rmse"], rel=1e-9)
        assert a["control_energy"] == pytest.approx(b["control_energy"], rel=1e-9)


@pytest.mark.parametrize(
    ("edges", "text"),
    [
        ([[0, 1], [1, 2], [3, 4], [4, 3]], "UAV 3 is cut off"),
        ([[0, 1], [1, 2], [2, 3], [3, 0]], "goes into the leader"),
        ([[0, 1], [1, 2], [2, 3], [3, 5]], "names UAV 5"),
        ([[0, 1], [1, 1], [1, 2], [2, 3], [3, 4]], "self-loop"),
        ([[0, 1], [0, 1], [1, 2], [2, 3], [3, 4]], "listed twice"),
    ],
)
def test_a_bad_graph_is_rejected_naming_the_follower(edges: list, text: str) -> None:
    with pytest.raises(ScenarioError, match=text) as err:
        ppcrl.load_scenario("paper", {**NB, "communication.edges": edges})
    assert err.value.field == "communication.edges"


def test_a_cut_off_follower_on_the_command_line_is_one_line(tmp_path) -> None:
    out = CliRunner().invoke(
        app,
        ["run", "paper", "--out", str(tmp_path / "r"), "--set",
         "communication.information=neighbours", "--set",
         "communication.switch=[{at_s=5.0, edges=[[0,1],[1,2],[2,3]]}]"],
    )  # fmt: skip
    assert out.exit_code == 2
    lines = out.output.strip().splitlines()
    assert len(lines) == 1 and "communication.switch.0.edges" in lines[0]
    assert "UAV 4 is cut off" in lines[0]
    assert not (tmp_path / "r").exists()


def test_a_start_outside_the_funnel_of_the_consensus_error_is_rejected() -> None:
    # each true error is inside ζ(0) = 4 m, UAV 2's relative to UAV 1 (its only neighbour) is not
    over = {
        "communication.edges": [[0, 1], [1, 2], [0, 3], [0, 4]],
        "followers.uavs.0.initial_error": [-3.0, 0.0, 0.0],
        "followers.uavs.1.initial_error": [3.0, 0.0, 0.0],
    }
    ppcrl.load_scenario("paper", over)  # leader information: fine
    with pytest.raises(ScenarioError, match="UAV 2 starts outside its funnel on x: consensus"):
        ppcrl.load_scenario("paper", {**NB, **over})


def test_edge_loss_runs_to_completion_and_repeats_bit_for_bit(fig1: ppcrl.Result) -> None:
    a = _run(**{"link.loss_probability": 0.2})
    b = _run(**{"link.loss_probability": 0.2})
    assert not a.metrics["diverged"] and np.isfinite(a.series("x")).all()
    assert np.array_equal(a.series("x"), b.series("x"))
    assert not np.array_equal(a.series("x"), fig1.series("x"))


def test_a_switching_topology_takes_effect_when_it_switches(fig1: ppcrl.Result) -> None:
    same = _run(**{"communication.switch": [{"at_s": 1.0, "edges": FIG1}]})
    assert np.array_equal(same.series("x"), fig1.series("x"))  # the same graph: no switch
    chain = _run(**{"communication.switch": [{"at_s": 1.0, "graph": "chain"}]})
    k = round(1.0 / chain.dt)
    assert np.array_equal(chain.series("x")[: k + 1], fig1.series("x")[: k + 1])
    assert not np.array_equal(chain.series("x")[k + 2 :], fig1.series("x")[k + 2 :])
    w = _controller_error(chain, k + 50, [[0, 1], [1, 2], [2, 3], [3, 4]])
    zeta = np.stack([chain.series(f"zeta_{c}")[k + 50] for c in "xyz"], axis=-1)
    e = np.stack([chain.series(f"e_{c}")[k + 50] for c in "xyz"], axis=-1)
    assert np.allclose(e, _transform(w, zeta), rtol=1e-9, atol=1e-9)
    assert not chain.metrics["diverged"]


def test_a_lost_neighbour_leaves_its_last_message() -> None:
    r = _run(**{"faults.loss": [{"uav": 1, "time_s": 5.0}]})
    assert r.metrics["lost_uavs"] == [1] and not r.metrics["diverged"]
    assert np.isfinite(r.series("x")[-1, 1:]).all()  # UAVs 2–4 fly on


def test_graphs_compile_into_windows() -> None:
    sc = ppcrl.load_scenario(
        "paper",
        {
            "communication.switch": [
                {"at_s": 5.0, "graph": "chain"},
                {"at_s": 9.0, "edges": FIG1},
            ]
        },
    )
    pairs, win = graph.compile_graph(sc.communication, 4)
    rows = {
        (int(a), int(b), float(on), float(off))
        for (a, b), (on, off) in zip(pairs, win, strict=True)
    }
    inf = float("inf")
    # 0→1 and 1→2 are in all three graphs: one window each; 1→3 leaves for the chain and
    # comes back; 2→3 and 3→4 stay from the chain on
    assert (-1, 0, 0.0, inf) in rows and (0, 1, 0.0, inf) in rows
    assert (0, 2, 0.0, 5.0) in rows and (0, 2, 9.0, inf) in rows
    assert (1, 2, 0.0, inf) in rows and (2, 3, 0.0, inf) in rows
    assert list(pairs[:, 1]) == sorted(pairs[:, 1])  # by receiver
    tree = graph.generated("tree", 6)
    assert tree[:, 0].tolist() == [-1, 0, 0, 1, 1, 2]
    assert graph.generated("chain", 3)[:, 0].tolist() == [-1, 0, 1]
