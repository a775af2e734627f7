"""The controller kind mpc: receding-horizon NMPC through the engine's metrics, outputs and
campaigns (ppcrl.optimal.mpc)."""

import json
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
from typer.testing import CliRunner

import ppcrl
from ppcrl.campaign import run_campaign
from ppcrl.campaign.runner import read_spec_text
from ppcrl.cli import app
from ppcrl.core.tile import SMALL_T
from ppcrl.engine.batch import build_batch, structure_key
from ppcrl.engine.driver import choose_kernel
from ppcrl.engine.setup import resolve
from ppcrl.scenario import load_scenario

runner = CliRunner()


def _deterministic(m: dict) -> dict:
    m = dict(m)
    m.pop("wall_time_s")
    m["mpc"] = {k: v for k, v in m["mpc"].items() if k != "compute"}
    return m


def test_run_paper_mpc_holds_the_funnel_and_reports_its_compute(tmp_path: Path) -> None:
    out = tmp_path / "run"
    res = runner.invoke(
        app,
        [
            *("run", "paper", "--controller", "mpc", "--strict", "--set", "sim.duration=4"),
            *("--no-figures", "--no-acmi", "--out", str(out)),
        ],
    )
    assert res.exit_code == 0, res.output
    assert "verdict: funnel held" in res.output
    line = next(x for x in res.output.splitlines() if x.startswith("mpc:"))
    assert "solves, 0 fallbacks" in line and "ms per step" in line
    m = json.loads((out / "metrics.json").read_text())
    assert m["max_funnel_ratio"] < 1.0 and m["funnel_violations"] == 0
    # 4 followers, a solve every 0.1 s over steps 0 … 400
    assert m["mpc"]["solves"] == 4 * 41 and m["mpc"]["fallbacks"] == 0
    assert m["mpc"]["statuses"] == {"Solve_Succeeded": 164}
    c = m["mpc"]["compute"]
    assert 0 < c["per_step_ms"] < c["per_solve_ms_median"] <= c["per_solve_ms_max"]
    assert 'kind = "mpc"' in (out / "scenario.toml").read_text()


def test_mpc_is_deterministic_holds_its_command_and_beats_ppc_rl_on_j() -> None:
    sc = load_scenario("paper", ["sim.duration=5"])
    # its own kernel variant (the external law), apart from the other kinds' batches
    b = build_batch([resolve(sc, "mpc")])
    assert choose_kernel(b).key == (7, SMALL_T, False, False, False, True)
    assert structure_key(resolve(sc, "mpc")) != structure_key(resolve(sc, "no-rl"))
    a, b = (ppcrl.simulate(sc, controller="mpc") for _ in range(2))
    assert _deterministic(a.metrics) == _deterministic(b.metrics)
    np.testing.assert_array_equal(a.log, b.log)
    # the command is held over each 0.1 s interval (10 steps): the engine's limits are off
    df = a.to_pandas()
    v = df[df.uav == 1].v_cmd.to_numpy()
    assert np.all(np.diff(v[:500].reshape(50, 10), axis=1) == 0.0)
    assert np.any(np.diff(v[::10]) != 0.0)
    ppc = ppcrl.simulate(sc, controller="ppc-rl").metrics
    assert a.metrics["cost_integral"] < 0.9 * ppc["cost_integral"]
    assert a.metrics["max_funnel_ratio"] < 1.0


def test_mpc_under_faults_sees_what_the_others_see_and_estimates_the_wind() -> None:
    wind = ["wind.constant=[0.0, 2.0, 0.0]"]
    held = ppcrl.simulate(load_scenario("paper", ["sim.duration=4", *wind]), controller="mpc")
    assert held.metrics["max_funnel_ratio"] < 1.0 and held.metrics["mpc"]["fallbacks"] == 0
    # without the disturbance estimate the crosswind pushes it out of the funnel
    blind = ["sim.duration=3", *wind]
    blind += ["controller.mpc.disturbance_gain=0", "controller.mpc.disturbance_rate_gain=0"]
    out = ppcrl.simulate(load_scenario("paper", blind), controller="mpc").metrics
    assert out["max_funnel_ratio"] > 1.0
    # with sensor noise the controller reads its measured position: the run differs
    noisy = ["sim.duration=2", "sensors.noise_sigma_m=0.05", "navigation.check=false"]
    clean = ppcrl.simulate(load_scenario("paper", ["sim.duration=2"]), controller="mpc")
    n = ppcrl.simulate(load_scenario("paper", noisy), controller="mpc")
    assert n.metrics["max_funnel_ratio_measured"] != clean.metrics["max_funnel_ratio_measured"]
    assert n.metrics["cost_integral"] != clean.metrics["cost_integral"]


def test_mpc_refuses_what_it_cannot_fly_in_one_line(tmp_path: Path) -> None:
    cases = [
        (
            ["--set", "controller.mpc.interval_s=0.015", "--set", "controller.mpc.horizon_s=0.15"],
            "controller.mpc.interval_s: must be a whole number of sim.dt",
        ),
        (["--set", "controller.mpc.horizon_s=0.25"], "controller.mpc: horizon_s must be"),
        (["--set", "safety.filter=true"], "safety.filter"),
        (["--set", "formation.frame=leader"], "formation.frame"),
    ]
    for j, (args, field) in enumerate(cases):
        out = tmp_path / f"r{j}"
        res = runner.invoke(app, ["run", "paper", "--controller", "mpc", *args, "--out", str(out)])
        lines = [x for x in res.output.splitlines() if x.strip()]
        assert res.exit_code == 2 and len(lines) == 1 and field in lines[0], res.output
        assert not out.exists()


def test_the_robustness_campaign_can_include_mpc(tmp_path: Path) -> None:
    text, _, _ = read_spec_text("robustness")
    text = text.replace(
        'controllers = ["ppc-rl", "no-rl", "no-ppc"]', 'controllers = ["ppc-rl", "mpc"]'
    )
    # one run per setting (30), 0.2 s each: solves at steps 0, 10 and 20
    text = text.replace("runs = 2000", "runs = 30").replace("chunk_size = 250", "chunk_size = 30")
    # a 0.5 s horizon (5 blocks, the default's quarter): what is tested is the campaign's
    # handling of the kind, not the plan's length
    text = text.replace(
        "[set]\n", '[set]\n"sim.duration" = 0.2\n"controller.mpc.horizon_s" = 0.5\n', 1
    )
    for a, b in (("1.0", "0.05"), ("3.0", "0.1"), ("30.0", "0.15")):  # the switching times
        text = text.replace(f"at_s = {a}", f"at_s = {b}")
    spec = tmp_path / "robustness-mpc.toml"
    spec.write_text(text)
    run_campaign(spec, tmp_path / "out", workers=1)
    rows = pq.read_table(tmp_path / "out" / "results.parquet").to_pandas()
    mpc = rows[rows.controller == "mpc"]
    # every case but the separation filter's flies (neighbours, Kalman, limits included)
    assert len(mpc) == 30 and (mpc.status == "failed").sum() == 0
    assert mpc[mpc.status == "rejected"].error.tolist() == [
        "ScenarioError: safety.filter: the kind mpc has no filter seam"
    ]
    ok = mpc[mpc.status == "ok"]
    assert (ok.mpc_solves == 4 * 3).all() and ok.mpc_fallbacks.notna().all()
    assert rows[rows.controller == "ppc-rl"].mpc_solves.isna().all()
    assert "mpc" in (tmp_path / "out" / "summary.md").read_text()


def test_a_failed_solve_falls_back_and_is_counted() -> None:
    # one IPOPT iteration cannot solve: every solve falls back (the first ones to the
    # leader's command, later ones to what a solved plan had left)
    sc = load_scenario("paper", ["sim.duration=1", "controller.mpc.max_iter=1"])
    m = ppcrl.simulate(sc, controller="mpc").metrics["mpc"]
    assert m["solves"] == 4 * 11 and m["fallbacks"] == m["solves"]
    assert m["statuses"] == {"Maximum_Iterations_Exceeded": 44}
    ok = ppcrl.simulate(load_scenario("paper", ["sim.duration=1"]), controller="mpc")
    assert ok.metrics["mpc"]["fallbacks"] == 0
