"""`ppcrl bench --quick --json F` writes every figure with sane values (no timing asserts:
the speed targets are read from the benchmark's output, never tested)."""

import json
import math
from pathlib import Path

import pytest
from typer.testing import CliRunner

from ppcrl.cli import app

KEYS = (
    "paper_sim_seconds",
    "paper_realtime_factor",
    "naive_agent_step_seconds",
    "solve_ivp_agent_step_seconds",
    "ratio_vs_naive",
    "ratio_vs_solve_ivp",
    "accuracy_vs_solve_ivp_m",
    "throughput",
    "warmup_seconds_cold",
    "warmup_seconds_cached",
    "warmup_seconds_cold_batch",
    "warmup_seconds_cached_batch",
    "cpu_count",
)


@pytest.fixture(scope="module")
def bench(tmp_path_factory: pytest.TempPathFactory) -> dict:
    path = tmp_path_factory.mktemp("bench") / "bench.json"
    res = CliRunner().invoke(app, ["bench", "--quick", "--json", str(path)])
    assert res.exit_code == 0, res.output
    assert "figures and targets" in res.output
    return json.loads(Path(path).read_text())


def test_every_key_is_written(bench: dict) -> None:
    for k in KEYS:
        assert k in bench, k


def test_values_are_sane(bench: dict) -> None:
    pos = (
        "paper_sim_seconds",
        "paper_realtime_factor",
        "naive_agent_step_seconds",
        "solve_ivp_agent_step_seconds",
        "warmup_seconds_cold",
        "warmup_seconds_cached",
        "warmup_seconds_cold_batch",
        "warmup_seconds_cached_batch",
    )
    for k in pos:
        assert math.isfinite(bench[k]) and bench[k] > 0, k
    assert bench["paper_realtime_factor"] == pytest.approx(60.0 / bench["paper_sim_seconds"])
    assert bench["cpu_count"] >= 1
    assert 0 <= bench["accuracy_vs_solve_ivp_m"] < 1e-6
    assert bench["solve_ivp_agent_step_seconds"] > bench["paper_sim_seconds"] / (6000 * 4)


def test_throughput_rows(bench: dict) -> None:
    rows = bench["throughput"]
    assert [r["agents"] for r in rows] == [4, 64, 1024, 16384, 131072]
    for r in rows:
        assert r["agent_steps_per_second"] > 0
        assert r["peak_bytes_per_agent"] > 0
        assert r["agent_step_seconds"] == pytest.approx(1.0 / r["agent_steps_per_second"])
    for key in ("ratio_vs_naive", "ratio_vs_solve_ivp"):
        assert {"4", "16384"} <= set(bench[key])
        assert all(v > 0 for v in bench[key].values())
