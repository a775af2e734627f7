"""`ppcrl reproduce --quick` writes every file, and every number of the report is in
results.json."""

import json
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from typer.testing import CliRunner

from ppcrl.cli import app
from ppcrl.reproduce import measures as ms
from ppcrl.reproduce.claims import VERDICTS, evaluate_claims
from ppcrl.reproduce.report import FIGURES
from ppcrl.reproduce.run import RUN_DIR


@pytest.fixture(scope="module")
def quick_out(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, float]:
    import ppcrl
    from ppcrl.engine.setup import resolve

    # compile (or load) the kernels first (no time is asserted: the suite's time is CI's)
    sc = ppcrl.load_scenario("paper", overrides={"sim.duration": 0.1})
    ppcrl.simulate_runs([resolve(sc, "ppc-rl"), resolve(sc, "literal")], log_every=1)
    out = tmp_path_factory.mktemp("reproduce")
    result = CliRunner().invoke(app, ["reproduce", "--quick", "--out", str(out)])
    assert result.exit_code == 0, result.output
    return out, 0.0


def test_quick_writes_every_file(quick_out: tuple[Path, float]) -> None:
    out, _ = quick_out
    for name in ("report.md", "report.html", "results.json"):
        assert (out / name).stat().st_size > 0, name
    figs = sorted(p.name for p in (out / "figures").glob("*.png"))
    assert figs == sorted(name for name, _ in FIGURES)
    assert len(figs) == 9
    for cfg in (
        "ppc-rl",
        "no-rl",
        "no-ppc",
        "no-ppc-tuned",
        "literal",
        "gain-nominal",
        "gain-low-kc",
        "gain-high-kc",
        "gain-high-ka",
    ):
        metrics = json.loads((out / RUN_DIR / cfg / "metrics.json").read_text())
        assert "mse" in metrics and "candidates" in metrics
        assert (out / RUN_DIR / cfg / "scenario.toml").stat().st_size > 0
    for cond in ("clean", "disturbed"):
        rows = json.loads((out / RUN_DIR / f"seeds_{cond}.json").read_text())
        assert rows and {"seed", "config", "mse"} <= set(rows[0])


def test_html_inlines_every_figure(quick_out: tuple[Path, float]) -> None:
    html = (quick_out[0] / "report.html").read_text()
    assert html.count("data:image/png;base64,") == len(FIGURES)
    md = (quick_out[0] / "report.md").read_text()
    for name, _ in FIGURES:
        assert f"figures/{name}" in md


def test_results_json_is_strict_and_complete(quick_out: tuple[Path, float]) -> None:
    text = (quick_out[0] / "results.json").read_text()
    assert "NaN" not in text and "Infinity" not in text
    res = json.loads(text)
    assert res["plan"]["quick"] is True
    assert {
        "plan",
        "configs",
        "paper",
        "tuning",
        "nominal",
        "seeds",
        "table2",
        "claims",
        "meta",
    } <= set(res)
    assert res["meta"]["wall_time_s"] > 0
    # the claims in the file are what the pure function gives on the file's numbers
    assert [c["verdict"] for c in evaluate_claims(res)] == [c["verdict"] for c in res["claims"]]
    assert all(c["verdict"] in VERDICTS for c in res["claims"])
    # Table 2 flags the cases that break (24)
    flags = {c["case"]: c["meets_condition_24"] for c in res["table2"]["cases"]}
    assert flags == {"nominal": True, "low-kc": False, "high-kc": False, "high-ka": True}
    # the tuned No-PPC uses the sweep's best c
    assert res["configs"]["no-ppc-tuned"]["c"] == res["tuning"]["c_tuned"]


def _numbers(x: Any, acc: list[float]) -> list[float]:
    if isinstance(x, bool) or x is None:
        return acc
    if isinstance(x, int | float):
        acc.append(float(x))
    elif isinstance(x, dict):
        for v in x.values():
            _numbers(v, acc)
    elif isinstance(x, list):
        for v in x:
            _numbers(v, acc)
    elif isinstance(x, str):
        acc.extend(float(t) for t in NUM.findall(x))
    return acc


NUM = re.compile(r"(?<![\w.])-?\d+(?:\.\d+)?(?:e[+-]?\d+)?")


def test_every_number_in_the_report_is_in_results(quick_out: tuple[Path, float]) -> None:
    out = quick_out[0]
    res = json.loads((out / "results.json").read_text())
    forms: set[str] = set()
    for v in _numbers(res, []):
        forms |= {
            f"{v:.2g}",
            f"{v:.3g}",
            f"{v:.4g}",
            f"{v:g}",
            f"{v * 100:.0f}",
            f"{v * 100:.1f}",
            str(v),
        }
        if v == int(v):
            forms.add(str(int(v)))
    md = re.sub(r"!\[[^\]]*\]\([^)]*\)", "", (out / "report.md").read_text())
    missing = sorted({t for t in NUM.findall(md) if t not in forms and t.lstrip("-") not in forms})
    assert not missing, f"numbers in report.md not in results.json: {missing}"


# ---------------------------------------------------------------- measures


def test_convergence_time_and_reversals() -> None:
    t = np.linspace(0.0, 10.0, 1001)
    y = np.exp(-t)
    tc = ms.convergence_time(t, y, 0.02)
    assert tc == pytest.approx(-np.log(0.02), abs=0.02)
    assert ms.convergence_time(t, np.ones_like(t)) is None
    assert ms.turning_points(y, 0.01) == 0
    s = np.sin(2 * np.pi * 0.5 * t)  # 5 periods: 10 extrema, each a reversal
    assert ms.turning_points(s, 0.1) == 10
    assert ms.turning_points(s + 1e-4 * np.sin(400 * t), 0.1) == 10  # jitter below the band
    assert ms.overshoot(np.array([1.0, 0.2, -0.3, 0.0])) == pytest.approx(0.3)
    assert ms.overshoot(np.array([2.0, -0.5]), relative=False) == pytest.approx(0.5)


def test_gain_condition_matches_the_paper() -> None:
    assert ms.gain_condition(0.8, 1.0) and ms.gain_condition(0.8, 1.2)
    assert not ms.gain_condition(0.4, 1.0) and not ms.gain_condition(1.2, 1.0)


def test_candidate_match_finds_the_matching_candidate() -> None:
    vals = {
        cfg: {key: {m: 1.0 for m in ("mse", "rmse", "mae")} for key, *_ in ms.CANDIDATES}
        for cfg in ("ppc-rl", "no-ppc", "no-rl")
    }
    for cfg, p in ms.PAPER_TABLE3.items():
        vals[cfg]["norm_steady"] = {m: 1.5 * v for m, v in p.items()}
    m = ms.match_candidates(vals)
    assert m["matching"] == ["norm_steady"] and m["closest"] == "norm_steady"
    assert m["candidates"]["norm_steady"]["worst_factor"] == pytest.approx(1.5)
    assert m["candidates"]["norm_steady"]["paper_order_on_mse"]


def test_paper_values_appear_as_printed(quick_out: tuple[Path, float]) -> None:
    md = (quick_out[0] / "report.md").read_text()
    for value in ("0.000999", "0.031613", "0.009885", "0.030153", "0.173645", "0.129873"):
        assert value in md
    for value in ("0.002762", "0.052556", "0.028103", "| 11.7 |", "| 17.0 |", "| 8.8 |"):
        assert value in md
    assert "| 13.0 |" in md


def test_the_report_flies_fig1_graph_beside_leader_information(
    quick_out: tuple[Path, float],
) -> None:
    res = json.loads((quick_out[0] / "results.json").read_text())
    topo = res["topology"]
    assert topo["edges"] == [[0, 1], [1, 2], [1, 3], [2, 3], [3, 4]]  # scenarios/paper.toml
    assert set(topo["runs"]) == {"ppc-rl", "no-rl", "no-ppc", "ppc-rl-estimate"}
    own, lead = topo["runs"]["ppc-rl"], res["nominal"]["runs"]["ppc-rl"]
    assert own["rmse"] != lead["rmse"]  # the graph changes the run
    # the ratio the controller saw is the consensus error's, not the true one's
    assert own["max_funnel_ratio_measured"] != own["max_funnel_ratio"]
    md = (quick_out[0] / "report.md").read_text()
    assert "## Fig. 1's communication graph" in md
    assert md.count("neighbours, own velocity") == 3
