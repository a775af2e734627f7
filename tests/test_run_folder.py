"""Runs a user can trust: --out never touches what ppcrl did not write, the run folder says
exactly what ran (and reruns to the same numbers), a verdict and --strict for scripts, and
a notebook-style API."""

import json
import stat
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

import ppcrl
from ppcrl.cli import app
from ppcrl.core.kinds import KINDS
from ppcrl.provenance import VOLATILE
from ppcrl.run_folder import MARKER

runner = CliRunner()
QUICK = ["--no-figures", "--no-acmi", "--set", "sim.duration=2"]


def _tree(root: Path) -> dict[str, bytes | None]:
    return {
        str(p.relative_to(root)): (None if p.is_dir() else p.read_bytes())
        for p in sorted(root.rglob("*"))
    }


def _refused(args: list[str], root: Path, rule: str) -> None:
    before = _tree(root)
    res = runner.invoke(app, ["run", "paper", *QUICK, *args])
    assert res.exit_code == 2, res.output
    lines = res.output.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: --out: ") and rule in lines[0]
    assert _tree(root) == before


def test_out_never_replaces_what_ppcrl_did_not_write(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    work = tmp_path / "work"
    work.mkdir()
    (work / "analysis.py").write_text("print('mine')\n")
    folder = work / "notes"
    folder.mkdir()
    (folder / "todo.txt").write_text("keep")
    ro = work / "readonly"
    ro.mkdir()
    (ro / "data.csv").write_text("1,2\n")
    ro.chmod(stat.S_IRUSR | stat.S_IXUSR)
    (work / "link").symlink_to(folder)
    monkeypatch.chdir(work)
    try:
        _refused(["--out", "analysis.py"], tmp_path, "exists and is not a folder")
        _refused(["--out", "notes"], tmp_path, "holds files ppcrl did not write")
        _refused(["--out", "."], tmp_path, "is the working folder or holds it")
        _refused(["--out", ".."], tmp_path, "is the working folder or holds it")
        _refused(["--out", "readonly"], tmp_path, "holds files ppcrl did not write")
        _refused(["--out", "link"], tmp_path, "is a symbolic link")
    finally:
        ro.chmod(stat.S_IRWXU)


def test_a_previous_run_is_replaced_but_not_once_a_user_file_is_added(tmp_path: Path) -> None:
    out = tmp_path / "run"
    assert runner.invoke(app, ["run", "paper", *QUICK, "--out", str(out)]).exit_code == 0
    listed = json.loads((out / MARKER).read_text())["files"]
    assert {"metrics.json", "scenario.toml", "timeseries.parquet"} <= set(listed)
    assert runner.invoke(app, ["run", "paper", *QUICK, "--out", str(out)]).exit_code == 0
    (out / "my-notes.md").write_text("mine")
    _refused(["--out", str(out)], tmp_path, "holds files ppcrl did not write")
    empty = tmp_path / "empty"
    empty.mkdir()
    assert runner.invoke(app, ["run", "paper", *QUICK, "--out", str(empty)]).exit_code == 0
    assert (empty / "metrics.json").is_file()


def test_default_out_is_a_fresh_folder_per_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    for _ in range(2):
        assert runner.invoke(app, ["run", "paper", *QUICK]).exit_code == 0
    res = runner.invoke(app, ["run", "paper", *QUICK, "--controller", "no-rl"])
    assert res.exit_code == 0 and "wrote runs/paper-no-rl-1" in res.output
    names = sorted(p.name for p in (tmp_path / "runs").iterdir())
    assert names == ["paper-no-rl-1", "paper-ppc-rl-1", "paper-ppc-rl-2"]


@pytest.mark.parametrize("kind", KINDS)
def test_the_run_folder_reruns_to_the_same_metrics(kind: str, tmp_path: Path) -> None:
    first = tmp_path / "first"
    args = ["--no-figures", "--no-acmi", "--set", "sim.duration=3", "--set", "sim.seed=4"]
    res = runner.invoke(
        app, ["run", "vee-manoeuvre", "--controller", kind, *args, "--out", str(first)]
    )
    assert res.exit_code in (0, 3), res.output
    again = tmp_path / "again"
    res2 = runner.invoke(app, ["run", str(first / "scenario.toml"), "--out", str(again)])
    assert res2.exit_code == res.exit_code, res2.output
    m1, m2 = (json.loads((d / "metrics.json").read_text()) for d in (first, again))
    p1, p2 = m1.pop("provenance"), m2.pop("provenance")
    assert p1["controller"] == p2["controller"] == kind and p1["seed"] == 4
    assert {k: v for k, v in p1.items() if k not in VOLATILE} == {
        k: v for k, v in p2.items() if k not in VOLATILE
    }
    m1.pop("wall_time_s", None), m2.pop("wall_time_s", None)
    for m in (m1, m2):  # the kind mpc's compute times vary like the wall time
        m.get("mpc", {}).pop("compute", None)
    assert m1 == m2
    assert f'kind = "{kind}"' in (first / "scenario.toml").read_text()


def test_verdict_and_strict(tmp_path: Path) -> None:
    ok = runner.invoke(app, ["run", "paper", "--strict", *QUICK[:2], "--out", str(tmp_path / "a")])
    assert ok.exit_code == 0
    assert ok.output.splitlines()[-1].startswith("verdict: funnel held (worst |ω|/ζ 0.916)")
    bad = runner.invoke(
        app,
        [
            "run",
            "paper",
            "--strict",
            "--controller",
            "no-ppc",
            *QUICK[:2],
            "--out",
            str(tmp_path / "b"),
        ],
    )
    assert bad.exit_code == 4, bad.output
    assert "verdict: funnel LEFT" in bad.output
    plain = runner.invoke(
        app, ["run", "paper", "--controller", "no-ppc", *QUICK[:2], "--out", str(tmp_path / "c")]
    )
    assert plain.exit_code == 0  # without --strict the verdict is only reported


def test_units_in_the_time_series(tmp_path: Path) -> None:
    out = tmp_path / "run"
    assert runner.invoke(app, ["run", "paper", *QUICK, "--out", str(out)]).exit_code == 0
    units = json.loads(pq.read_schema(out / "timeseries.parquet").metadata[b"units"])
    assert units["psi"] == "rad" and units["t"] == "s" and units["leader_v"] == "m/s"
    assert set(units) == set(pq.read_schema(out / "timeseries.parquet").names)


def test_notebook_style_api(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    res = ppcrl.simulate("paper")
    figs = res.plot()
    assert sorted(figs) == [
        "fig3_position_errors",
        "fig4_attitude_errors",
        "fig5_weights",
        "fig6_costs",
        "fig7_adaptive",
    ]
    assert all(len(f.axes) >= 2 for f in figs.values())
    assert not list(tmp_path.iterdir())  # nothing written
    text = repr(res)
    assert text.startswith("Result(scenario='paper', controller='ppc-rl'") and len(text) < 300
    with pytest.raises(ValueError, match="controller: must be one of ppc-rl"):
        ppcrl.simulate("paper", controller="ppcrl")
    batch = ppcrl.simulate_runs([ppcrl.load_scenario("paper")], log_every=0)
    assert batch[0].metrics["rmse"] == res.metrics["rmse"]


def test_load_run_gives_back_the_result(tmp_path: Path) -> None:
    out = tmp_path / "run"
    args = ["run", "paper", "--controller", "no-rl", "--out", str(out), *QUICK]
    assert runner.invoke(app, args).exit_code == 0
    back = ppcrl.load_run(out)
    direct = ppcrl.simulate(ppcrl.load_scenario("paper", ["sim.duration=2"]), controller="no-rl")
    assert back.resolved.kind == "no-rl"
    assert direct.log is not None and back.log is not None
    np.testing.assert_array_equal(back.log, direct.log)
    np.testing.assert_array_equal(back.leader_log, direct.leader_log)
    assert back.metrics["rmse"] == direct.metrics["rmse"]


def test_campaign_and_reproduce_refuse_a_foreign_folder(tmp_path: Path) -> None:
    from ppcrl.campaign import run_campaign
    from ppcrl.errors import ScenarioError
    from ppcrl.reproduce import run_reproduce

    folder = tmp_path / "mine"
    (folder / "figures").mkdir(parents=True)
    (folder / "figures" / "plot.png").write_bytes(b"mine")
    (folder / "summary.md").write_text("mine")
    before = _tree(tmp_path)
    with pytest.raises(ScenarioError, match="holds files but no campaign"):
        run_campaign("robustness", folder)
    with pytest.raises(ScenarioError, match="holds files ppcrl did not write"):
        run_reproduce(folder, quick=True)
    assert _tree(tmp_path) == before


def test_bench_json_never_replaces_a_foreign_file(tmp_path: Path) -> None:
    mine = tmp_path / "results.json"
    mine.write_text('{"mine": true}\n')
    res = runner.invoke(app, ["bench", "--quick", "--json", str(mine)])
    assert res.exit_code == 2
    assert res.output.strip() == f"error: --json: {mine} exists and is not a ppcrl bench file"
    assert mine.read_text() == '{"mine": true}\n'


def test_version_and_short_help() -> None:
    res = runner.invoke(app, ["--version"])
    assert res.exit_code == 0 and res.output.strip() == f"ppcrl {ppcrl.__version__}"
    for cmd in (
        ["run"],
        ["validate"],
        ["campaign"],
        ["bench"],
        ["reproduce"],
        ["scenario", "show"],
    ):
        res = runner.invoke(app, [*cmd, "-h"])
        assert res.exit_code == 0 and f"{cmd[-1]} [OPTIONS]" in res.output, cmd


def test_suspicious_but_legal_input_warns_one_line_each(tmp_path: Path) -> None:
    res = runner.invoke(
        app,
        [
            *("validate", "paper", "--set", "leader.segments=[{start = 30.0, speed = 100.0}]"),
            *("--set", "leader.course_deg=1.5708", "--set", "origin.altitude_m=-600.0"),
        ],
    )
    assert res.exit_code == 0
    warnings = [line for line in res.output.splitlines() if line.startswith("warning: ")]
    assert [w.split(":")[1].strip() for w in warnings] == [
        "leader.segments.0.speed",
        "leader.course_deg",
        "leader.position",
    ]
    assert "warning" not in runner.invoke(app, ["validate", "paper"]).output
    # a leader already outside the envelope at the start is not a warning: no follower can
    # close on its slot, and the funnel check refuses it in one line
    fast = runner.invoke(app, ["validate", "paper", "--set", "leader.speed=100.0"])
    assert fast.exit_code == 2 and "no along-track speed towards its slot" in fast.output
    args = ["run", "paper", "--no-figures", "--acmi-rate", "500", "--set", "sim.duration=1"]
    capped = runner.invoke(app, [*args, "--out", str(tmp_path / "r")])
    assert capped.exit_code == 0
    assert "warning: --acmi-rate: 500 frames/s is capped at 100" in capped.output


def test_unset_runs_paper_from_seeded_draws(tmp_path: Path) -> None:
    rmse = set()
    for seed in (0, 1):
        args = ["--unset", "followers.uavs.*.initial_error", "--set", f"sim.seed={seed}"]
        args += [
            "--set",
            "followers.initial_error_fraction=0.9",
            "--out",
            str(tmp_path / str(seed)),
        ]
        assert runner.invoke(app, ["run", "paper", *QUICK, *args]).exit_code == 0
        rmse.add(json.loads((tmp_path / str(seed) / "metrics.json").read_text())["rmse"])
    assert len(rmse) == 2  # the seed now matters
    bad = runner.invoke(app, ["validate", "paper", "--unset", "nope.x"])
    assert (
        bad.exit_code == 2
        and bad.output.strip() == "error: --unset: 'nope.x' is not in the scenario"
    )


def test_an_unknown_key_is_named_first(tmp_path: Path) -> None:
    typo = tmp_path / "typo.toml"
    typo.write_text('name = "t"\n[[follower.uavs]]\noffset = [20.0, 0.0, 0.0]\n')
    res = runner.invoke(app, ["validate", str(typo)])
    assert res.output.strip() == "error: follower: unknown key (not part of the schema)"


def test_annotated_show_loads_back_and_every_field_is_described() -> None:
    import tomllib

    from pydantic import BaseModel

    from ppcrl.scenario import schema
    from ppcrl.scenario.load import validate

    res = runner.invoke(app, ["scenario", "show", "vee-manoeuvre", "--annotated"])
    assert res.exit_code == 0
    assert "# autopilot rates η of (2) for speed, course, pitch (1/s)\neta = " in res.output
    assert "# horizon (s); > 0, ≤ 36000\nduration = 60.0" in res.output
    assert validate(tomllib.loads(res.output)) == ppcrl.load_scenario("vee-manoeuvre")
    for name in dir(schema):
        cls = getattr(schema, name)
        if isinstance(cls, type) and issubclass(cls, BaseModel) and cls is not schema.Strict:
            for field, info in cls.model_fields.items():
                sub = isinstance(info.annotation, type) and issubclass(info.annotation, BaseModel)
                assert sub or info.description, f"{name}.{field} has no description"
    js = json.loads(runner.invoke(app, ["scenario", "schema"]).output)
    assert js["title"] == "Scenario" and "followers" in js["required"]


def test_plot_redraws_a_run_folder(tmp_path: Path) -> None:
    out = tmp_path / "run"
    assert runner.invoke(app, ["run", "paper", *QUICK, "--out", str(out)]).exit_code == 0
    assert not (out / "figures").exists()
    res = runner.invoke(app, ["plot", str(out)])
    assert res.exit_code == 0, res.output
    assert (out / "figures" / "fig3_position_errors.png").is_file()
    assert (out / "trajectories_3d.html").is_file()
    from ppcrl.run_folder import ours

    assert ours(out)  # still a ppcrl run folder: a later run may replace it
    drawn = tmp_path / "drawn"  # the same run with its figures drawn as it ran
    assert runner.invoke(app, ["run", "paper", *QUICK[1:], "--out", str(drawn)]).exit_code == 0
    files = sorted(p.relative_to(drawn) for p in drawn.rglob("*") if p.suffix in (".png", ".html"))
    assert len(files) == 7
    for f in files:  # redrawn from the folder's time series: the same bytes
        assert (out / f).read_bytes() == (drawn / f).read_bytes(), f
    bad = runner.invoke(app, ["plot", str(tmp_path)])
    assert bad.exit_code == 2 and "is not a ppcrl run folder" in bad.output


def test_the_3d_view_has_one_scale_on_every_axis(tmp_path: Path) -> None:
    from matplotlib.figure import Figure

    import ppcrl.views3d as v

    seen: list[Figure] = []
    real = Figure.savefig

    def keep(self: Figure, *args: object, **kwargs: object) -> None:
        seen.append(self)
        real(self, *args, **kwargs)

    t = np.linspace(0, 10, 50)
    pos = np.zeros((50, 2, 3))
    pos[:, 0, 0] = 50 * t  # 500 m north
    pos[:, 1, 0] = 50 * t + 10
    pos[:, 1, 2] = 3 * t / 10  # a 3 m climb
    try:
        Figure.savefig = keep  # type: ignore[method-assign]
        v.plot_trajectories_png(tmp_path / "x.png", t=t, positions=pos, names=["L", "F"])
    finally:
        Figure.savefig = real  # type: ignore[method-assign]
    ax = seen[0].axes[0]
    spans = [np.ptp(ax.get_xlim()), np.ptp(ax.get_ylim()), np.ptp(ax.get_zlim())]  # type: ignore[attr-defined]
    assert max(spans) == pytest.approx(min(spans))


def test_compare_flies_every_controller_on_the_same_draws(tmp_path: Path) -> None:
    out = tmp_path / "cmp"
    args = ["compare", "vee-manoeuvre", "--controllers", "ppc-rl,no-ppc", "--out", str(out)]
    res = runner.invoke(app, [*args, "--set", "sim.duration=3"])
    assert res.exit_code == 0, res.output
    assert max(len(line) for line in res.output.splitlines()) <= 80
    data = json.loads((out / "compare.json").read_text())
    sc = ppcrl.load_scenario("vee-manoeuvre", ["sim.duration=3"])
    for kind in ("ppc-rl", "no-ppc"):  # each equals its own run: the same draws
        assert data[kind]["rmse"] == ppcrl.simulate(sc, controller=kind).metrics["rmse"]
    assert (out / "figures" / "compare.png").stat().st_size > 10_000
    assert "| ppc-rl |" in (out / "compare.md").read_text()
    bad = runner.invoke(app, ["compare", "paper", "--controllers", "ppc-rl,pid"])
    assert bad.exit_code == 2 and bad.output.startswith("error: --controllers: must list")
