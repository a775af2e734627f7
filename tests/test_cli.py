"""The CLI through typer's CliRunner: outputs, exit codes, one-line errors, nothing half-written."""

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from ppcrl.acmi import read_acmi
from ppcrl.cli import app

runner = CliRunner()
SHORT = ["--set", "sim.duration=4"]


def _run(*args: str):  # type: ignore[no-untyped-def]
    return runner.invoke(app, list(args), catch_exceptions=False)


def test_run_writes_every_output(tmp_path: Path) -> None:
    out = tmp_path / "run"
    res = _run("run", "paper", "--out", str(out), *SHORT)
    assert res.exit_code == 0, res.output
    metrics = json.loads((out / "metrics.json").read_text())
    for key in (
        "mse",
        "rmse",
        "mae",
        "steady_rmse",
        "max_funnel_ratio",
        "funnel_violations",
        "min_separation_m",
        "control_energy",
        "convergence_time_s",
        "diverged",
        "steps",
        "wall_time_s",
        "per_uav",
    ):
        assert key in metrics
    assert len(metrics["per_uav"]) == 4 and metrics["steps"] == 400
    assert "duration = 4.0" in (out / "scenario.toml").read_text()
    ts = pd.read_parquet(out / "timeseries.parquet")
    assert len(ts) == 401 * 4
    for col in (
        "t",
        "uav",
        "x",
        "v",
        "psi",
        "theta",
        "v_cmd",
        "omega_x",
        "zeta_x",
        "e_x",
        "psi_hat",
        "actor_norm",
        "critic_norm",
        "cost_V",
    ):
        assert col in ts.columns
    for fig in (
        "fig3_position_errors",
        "fig4_attitude_errors",
        "fig5_weights",
        "fig6_costs",
        "fig7_adaptive",
        "trajectories_3d",
    ):
        assert (out / "figures" / f"{fig}.png").stat().st_size > 10_000
    assert (out / "flight.acmi").exists() and (out / "trajectories_3d.html").exists()
    assert "all" in res.output and "RMSE" in res.output
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temp left


def test_acmi_of_the_run_reads_back_at_the_simulated_positions(tmp_path: Path) -> None:
    from ppcrl.acmi import read_acmi, to_local

    out = tmp_path / "run"
    assert _run("run", "paper", "--out", str(out), *SHORT, "--no-figures").exit_code == 0
    acmi = read_acmi(out / "flight.acmi")
    assert len(acmi.objects) == 5
    ts = pd.read_parquet(out / "timeseries.parquet")
    local = to_local(acmi, 34.25, 108.95, 0.0)
    times, pos = local[2]  # UAV 1 (object 0 is the leader)
    uav1 = ts[ts.uav == 1]
    assert len(times) >= 80  # 20 Hz over 4 s
    for t, p in zip(times, pos, strict=True):
        row = uav1.iloc[int(abs(uav1.t.to_numpy() - t).argmin())]
        assert abs(row.t - t) < 1e-6
        assert abs(p[0] - row.x) < 0.05 and abs(p[1] - row.y) < 0.05 and abs(p[2] - row.z) < 0.05


def test_acmi_frame_rate_up_to_every_step(tmp_path: Path) -> None:
    from ppcrl.acmi import read_acmi

    out = tmp_path / "run"
    args = ["run", "paper", "--out", str(out), "--set", "sim.duration=1", "--no-figures"]
    assert _run(*args, "--acmi-rate", "100").exit_code == 0
    assert len(read_acmi(out / "flight.acmi").frame_times) == 101
    assert _run(*args, "--acmi-rate", "5").exit_code == 0
    assert len(read_acmi(out / "flight.acmi").frame_times) == 6


def test_acmi_zip(tmp_path: Path) -> None:
    import zipfile

    out = tmp_path / "run"
    assert (
        _run("run", "paper", "--out", str(out), *SHORT, "--no-figures", "--acmi-zip").exit_code == 0
    )
    with zipfile.ZipFile(out / "flight.zip.acmi") as z:
        assert [n for n in z.namelist() if n.endswith(".txt.acmi")] == z.namelist()
        assert len(z.namelist()) == 1


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["paper-printed"], "error: followers.uavs.0: UAV 1 starts outside its funnel on x"),
        (["paper", "--set", "sim.dt=-1"], "error: sim.dt: Input should be greater than 0"),
        (["paper", "--set", "nope=1"], "error: nope: unknown key"),
        (["paper", "--controller", "pid"], "error: --controller: must be one of ppc-rl"),
        (["paper", "--set", "sim.dt"], "error: --set: 'sim.dt' must look like"),
        (["missing.toml"], "error: scenario: 'missing.toml' is neither a built-in"),
        (["paper", "--acmi-rate", "0"], "error: --acmi-rate: must be > 0"),
    ],
)
def test_bad_input_one_line_exit_2_nothing_written(
    tmp_path: Path, args: list[str], message: str
) -> None:
    out = tmp_path / "run"
    res = runner.invoke(app, ["run", *args, "--out", str(out)])
    assert res.exit_code == 2
    assert res.output.strip().startswith(message), res.output
    assert len(res.output.strip().splitlines()) == 1
    assert "Traceback" not in res.output
    assert not out.exists() and not list(tmp_path.iterdir())


def test_divergence_exits_3_and_keeps_what_it_wrote(tmp_path: Path) -> None:
    out = tmp_path / "run"
    res = runner.invoke(
        app,
        [
            "run",
            "paper",
            "--out",
            str(out),
            "--controller",
            "no-ppc",
            "--no-figures",
            "--set",
            "controller.c=1e300",
            "--set",
            "envelope.speed_max=1e308",
            "--set",
            "envelope.along_max=1e300",
            *SHORT,
        ],
    )
    assert res.exit_code == 3
    assert "diverged" in res.output
    m = json.loads((out / "metrics.json").read_text())
    assert m["diverged"] is True and m["diverged_time_s"] == pytest.approx(0.01)
    assert m["convergence_time_s"] is None


def test_literal_runs_to_the_end_or_stops_cleanly(tmp_path: Path) -> None:
    out = tmp_path / "lit"
    res = _run("run", "paper", "--out", str(out), "--controller", "literal", "--no-figures")
    assert res.exit_code in (0, 3)
    m = json.loads((out / "metrics.json").read_text())
    assert m["diverged"] is (res.exit_code == 3)
    assert m["max_funnel_ratio"] > 1  # the printed law does not regulate position


def test_scenario_list_show_validate(tmp_path: Path) -> None:
    res = _run("scenario", "list")
    assert "paper" in res.output and "paper-printed" in res.output
    show = _run("scenario", "show", "paper")
    assert show.exit_code == 0 and "[sensors]" in show.output and "k_c = 0.8" in show.output
    path = tmp_path / "s.toml"
    path.write_text(show.output)
    assert "ok: paper (4 followers, 6000 steps, about " in _run("validate", str(path)).output
    path.write_text(show.output.replace("k_c = 0.8", "k_c = 0.3"))
    res = runner.invoke(app, ["validate", str(path)])
    assert res.exit_code == 2 and res.output.startswith("error: controller: gain condition")


ALL_OUTPUTS = {
    "metrics.json",
    "scenario.toml",
    "timeseries.parquet",
    "flight.acmi",
    "trajectories_3d.html",
    "figures/trajectories_3d.png",
    "figures/fig3_position_errors.png",
}


def _written(out: Path) -> set[str]:
    return {str(p.relative_to(out)) for p in out.rglob("*") if p.is_file()}


def test_diverged_run_with_every_output_exits_3_and_keeps_them(tmp_path: Path) -> None:
    out = tmp_path / "run"
    res = runner.invoke(
        app,
        [
            *("run", "paper", "--out", str(out), "--controller", "no-ppc"),
            *("--set", "autopilot.eta=[300.0,300.0,300.0]", "--set", "sim.duration=3"),
        ],
    )
    assert res.exit_code == 3, res.output
    assert _written(out) >= ALL_OUTPUTS
    m = json.loads((out / "metrics.json").read_text())
    assert m["diverged"] is True
    acmi = read_acmi(out / "flight.acmi")
    assert 0 < acmi.frame_times[-1] < m["diverged_time_s"]
    table = pd.read_parquet(out / "timeseries.parquet")
    assert np.isfinite(table.drop(columns=["t", "uav"]).to_numpy()).all()


def test_lost_follower_with_every_output(tmp_path: Path) -> None:
    out = tmp_path / "run"
    res = _run(
        *("run", "paper", "--out", str(out), "--set", "sim.duration=2"),
        *("--set", "faults.loss=[{uav=2, time_s=1.0}]"),  # UAV 2: ACMI object 3
    )
    assert res.exit_code == 0, res.output
    assert _written(out) >= ALL_OUTPUTS
    assert read_acmi(out / "flight.acmi").objects[3].removed_t == pytest.approx(1.0, abs=0.06)


def test_user_text_is_never_markup(tmp_path: Path) -> None:
    out = tmp_path / "[bold]run"
    res = _run(
        *("run", "paper", "--out", str(out), "--no-figures", "--no-acmi"),
        *("--set", 'name="[/bold] [red]x"', "--set", "sim.duration=1"),
    )
    assert res.exit_code == 0
    assert "[/bold] [red]x · ppc-rl" in res.output and f"wrote {out}" in res.output
    ok = _run("validate", "paper", "--set", 'name="[/bold]"')
    assert ok.output.startswith("ok: [/bold] (4 followers")


def test_sigterm_mid_run_leaves_nothing_behind(tmp_path: Path) -> None:
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "big"
    cmd = [sys.executable, "-c", "import sys; from ppcrl.cli import main; sys.exit(main())"]
    args = ["run", "paper", "--out", str(out), "--set", "sim.log_every=0"]
    args += ["--set", "followers={pattern={kind='grid', count=4000, spacing=20.0}}"]
    args += ["--set", "sim.duration=600", "--set", "funnel.size_from_initial=true"]
    proc = subprocess.Popen([*cmd, *args], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 120
        while not list(tmp_path.glob(".big.*")):
            assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
            assert time.monotonic() < deadline
            time.sleep(0.01)
        time.sleep(0.5)  # inside the simulation
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=60) == 128 + signal.SIGTERM
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert not list(tmp_path.iterdir())


def test_a_rerun_swaps_the_new_result_in_at_once(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from ppcrl import atomic

    out = tmp_path / "run"
    args = ["run", "paper", "--out", str(out), "--no-figures", "--no-acmi", "--set"]
    assert _run(*args, "sim.duration=1").exit_code == 0
    swaps: list[bool] = []
    real = atomic.exchange

    def exchange(a: Path, b: Path) -> bool:
        swaps.append(real(a, b))
        return swaps[-1]

    monkeypatch.setattr(atomic, "exchange", exchange)
    assert _run(*args, "sim.duration=2").exit_code == 0
    assert swaps == [True]  # one atomic step: --out is never missing
    assert json.loads((out / "metrics.json").read_text())["steps"] == 200
    assert [p.name for p in tmp_path.iterdir()] == ["run"]
