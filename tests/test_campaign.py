"""Campaigns: spec rules, pure per-run seeds, Dask execution, SIGKILL + resume, failed runs.

The reliability contract: a run's row is a function of (spec, run index) only, so the
results do not depend on workers, chunk size or interruptions, bit for bit.
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

import ppcrl
from ppcrl.campaign import load_plan, run_campaign, worker
from ppcrl.campaign.spec import parse_spec
from ppcrl.campaign.summary import wilson
from ppcrl.cli import app
from ppcrl.engine.setup import resolve
from ppcrl.errors import CampaignIncomplete, ScenarioError
from ppcrl.scenario import load_scenario

BAD = Path(__file__).parent / "data" / "bad"

SPEC = """
name = "tiny"
scenario = "paper"
controllers = ["ppc-rl", "no-ppc"]
runs = {runs}
seed = 11
chunk_size = {chunk}
unset = ["followers.uavs.*.initial_error"]

[set]
"sim.duration" = {duration}
"followers.initial_error_fraction" = 0.9
"navigation.check" = false

[[vary]]
field = "sensors.noise_sigma_m"
values = [0.0, 0.1]

[[vary]]
field = "link.loss_probability"
distribution = "uniform"
low = 0.0
high = 0.5

[[vary]]   # mu0 < mu_inf = 0.2 in ~20% of the runs: those runs fail, the campaign goes on
field = "funnel.mu0"
distribution = "uniform"
low = -1.0
high = 5.0
"""


def _spec(
    tmp_path: Path, name: str = "tiny.toml", runs: int = 24, chunk: int = 4, duration: float = 8.0
) -> Path:
    path = tmp_path / name
    path.write_text(SPEC.format(runs=runs, chunk=chunk, duration=duration))
    return path


def _results(out: Path) -> pd.DataFrame:
    return pq.read_table(out / "results.parquet").to_pandas()


def _chunks(out: Path) -> list[Path]:
    return sorted((out / "chunks").glob("chunk-*.parquet"))


# ---- spec and plan --------------------------------------------------------------------------


def test_cli_bad_spec_exits_2_with_one_line(tmp_path: Path) -> None:
    res = CliRunner().invoke(
        app, ["campaign", str(BAD / "campaign-runs-zero.toml"), "--out", str(tmp_path / "x")]
    )
    assert res.exit_code == 2
    lines = [line for line in res.output.splitlines() if line.strip()]
    assert lines == ["error: runs: Input should be greater than or equal to 1"]
    assert not (tmp_path / "x").exists()


def test_builtin_robustness_spec() -> None:
    plan = load_plan("robustness")
    s = plan.spec
    assert s.scenario == "paper" and s.runs >= 1000
    assert s.controllers == ["ppc-rl", "no-rl", "no-ppc"]
    fields = {v.field for v in s.vary}
    assert {
        "sensors.noise_sigma_m",
        "link.delay_s",
        "link.loss_probability",
        "autopilot.delta_eta_range",
    } <= fields
    assert any(f.startswith("wind.") for f in fields)
    assert len(plan.settings) == 1 + sum(len(v.values or []) - 1 for v in s.vary)
    # initial errors are drawn inside 90% of the funnel (the listed ones are removed)
    errs = []
    for j in range(3):
        _, _, _, raw = plan.scenario_raw(j)
        sc = ppcrl.scenario.load.validate(raw)
        assert sc.followers.initial_error_fraction == 0.9
        assert all(u.initial_error is None for u in sc.followers.uavs or [])
        r = resolve(sc)
        err = r.init[:, :3] - np.array(sc.leader.position) - r.offsets
        assert np.all(np.abs(err) <= 0.9 * r.mu0)
        errs.append(err)
    assert not np.allclose(errs[0], errs[1])


def test_seeds_and_draws_are_pure_functions_of_spec_and_run(tmp_path: Path) -> None:
    a = load_plan(_spec(tmp_path, "a.toml", chunk=4))
    b = load_plan(_spec(tmp_path, "b.toml", chunk=7))
    assert a.digest != b.digest
    runs = [a.run_values(j) for j in range(24)]
    assert runs == [b.run_values(j) for j in range(24)]
    assert len({seed for _, seed, _ in runs}) == 24
    assert [s for s, _, _ in runs] == [j % 2 for j in range(24)]
    draws = [v["link.loss_probability"] for _, _, v in runs]
    assert all(0.0 <= d < 0.5 for d in draws) and len(set(draws)) == 24
    # the draws do not depend on the number of runs either
    c = load_plan(_spec(tmp_path, "c.toml", runs=48))
    assert [c.run_values(j) for j in range(24)] == runs


def test_chunk_size_does_not_change_rows(tmp_path: Path) -> None:
    a = load_plan(_spec(tmp_path, "a.toml", chunk=3, duration=4.0))
    b = load_plan(_spec(tmp_path, "b.toml", chunk=5, duration=4.0))
    rows_a = [r for c in range(a.spec.chunks) for r in worker.run_chunk(a, c)]
    rows_b = [r for c in range(b.spec.chunks) for r in worker.run_chunk(b, c)]
    ta, tb = worker.rows_table(a, rows_a), worker.rows_table(b, rows_b)
    assert ta.equals(tb)
    assert ta.num_rows == 48


def test_every_metric_is_a_column() -> None:
    res = ppcrl.simulate(load_scenario("paper", {"sim.duration": 2}), log_every=0)
    cols = set(worker.metric_columns(res.metrics))
    for key in res.metrics:
        if key == "candidates":
            continue
        assert key in cols or key in worker.SKIPPED_METRICS, key
    for part, stats in res.metrics["candidates"].items():
        for k in stats:
            assert f"candidates.{part}.{k}" in cols


# ---- failed runs ----------------------------------------------------------------------------


def test_a_run_that_raises_is_failed_and_the_chunk_completes(
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    plan = load_plan(_spec(tmp_path, duration=4.0))
    clean = worker.run_chunk(plan, 1)
    victim = clean[2]["seed"]
    real = worker._simulate

    def flaky(resolved):  # type: ignore[no-untyped-def]
        if any(r.scenario.sim.seed == victim and r.kind == "no-ppc" for r in resolved):
            raise RuntimeError("boom on\nthis run")
        return real(resolved)

    monkeypatch.setattr(worker, "_simulate", flaky)
    rows = worker.run_chunk(plan, 1)
    assert len(rows) == len(clean)
    for a, b in zip(rows, clean, strict=True):
        if a["seed"] == victim and a["controller"] == "no-ppc":
            assert a["status"] == "failed" and a["error"] == "RuntimeError: boom on this run"
            assert "rmse" not in a
        else:
            assert a == b  # retried run by run: the same bits


def test_invalid_draws_are_failed_rows_with_their_error(tmp_path: Path) -> None:
    plan = load_plan(_spec(tmp_path, duration=4.0))
    rows = [r for c in range(plan.spec.chunks) for r in worker.run_chunk(plan, c)]
    failed = [r for r in rows if r["status"] == "failed"]
    assert 0 < len(failed) < len(rows)
    for r in failed:
        _, _, values = plan.run_values(r["run"])
        assert values["funnel.mu0"] < 0.2
        assert r["error"] == "ScenarioError: funnel: mu0 must be at least mu_inf on every axis"
    table = worker.rows_table(plan, rows).to_pandas()
    assert table.loc[table.status == "failed", "rmse"].isna().all()
    assert table.loc[table.status == "ok", "rmse"].notna().all()


# ---- Dask execution, workers, SIGKILL and resume --------------------------------------------

KILL_RUNS, KILL_CHUNK, KILL_DURATION = 40, 4, 60.0


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """An uninterrupted run of the kill-test spec on two local workers."""
    d = tmp_path_factory.mktemp("ref")
    spec = _spec(d, runs=KILL_RUNS, chunk=KILL_CHUNK, duration=KILL_DURATION)
    run_campaign(str(spec), d / "out", workers=2)
    return d / "out"


def test_campaign_writes_results_summary_and_figures(reference: Path) -> None:
    df = _results(reference)
    assert len(df) == 2 * KILL_RUNS
    assert list(df["run"]) == [j for j in range(KILL_RUNS) for _ in range(2)]
    # failed: μ0 drawn below μ∞; rejected: a funnel the check finds the aircraft cannot meet
    assert {"ok", "failed"} <= set(df["status"]) <= {"ok", "failed", "rejected"}
    rejected = df[df.status == "rejected"]
    assert rejected["error"].str.contains("cannot follow its funnel").all()
    assert rejected["rmse"].isna().all()  # never run
    assert len(_chunks(reference)) == KILL_RUNS // KILL_CHUNK
    for name in ("summary.md", "summary.json", "manifest.json"):
        assert (reference / name).stat().st_size > 200
    figs = sorted((reference / "figures").glob("*.png"))
    assert [f.name for f in figs] == sorted(
        f"{f}.png" for f in ("sensors.noise_sigma_m", "link.loss_probability", "funnel.mu0")
    )
    assert all(f.stat().st_size > 20_000 for f in figs)
    import json

    summary = json.loads((reference / "summary.json").read_text())
    groups = {(g["controller"], g["setting"]): g for g in summary["groups"]}
    assert len(groups) == 4
    noisy = groups[("ppc-rl", 1)]
    ok = df[(df.controller == "ppc-rl") & (df.setting == 1) & (df.status == "ok")]
    k = int(((ok.funnel_violations > 0) | ok.diverged).sum())
    assert noisy["violation"]["count"] == k and noisy["ok"] == len(ok)
    assert noisy["violation"]["ci95"] == pytest.approx(list(wilson(k, len(ok))))
    assert noisy["max_funnel_ratio"]["q50"] == pytest.approx(ok.max_funnel_ratio.median())
    assert summary["failed_total"] == int((df.status == "failed").sum()) > 0
    md = (reference / "summary.md").read_text()
    assert "violation rate [95% CI]" in md and "sensors.noise_sigma_m=0.1" in md


def test_workers_and_chunk_size_do_not_change_results(tmp_path: Path, reference: Path) -> None:
    spec = _spec(tmp_path, runs=KILL_RUNS, chunk=7, duration=KILL_DURATION)
    run_campaign(str(spec), tmp_path / "one", workers=1)
    assert pq.read_table(tmp_path / "one" / "results.parquet").equals(
        pq.read_table(reference / "results.parquet")
    )


def _ppcrl_cmd() -> list[str]:
    script = Path(sys.executable).with_name("ppcrl")
    if script.is_file():
        return [str(script)]
    return [sys.executable, "-c", "import sys; from ppcrl.cli import main; sys.exit(main())"]


def test_sigkill_then_resume_gives_identical_results(tmp_path: Path, reference: Path) -> None:
    spec = _spec(tmp_path, runs=KILL_RUNS, chunk=KILL_CHUNK, duration=KILL_DURATION)
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [*_ppcrl_cmd(), "campaign", str(spec), "--out", str(out), "--workers", "1"],
        start_new_session=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        deadline = time.monotonic() + 120
        while not (out / "chunks").is_dir() or not _chunks(out):
            assert proc.poll() is None, "the campaign ended before it could be killed"
            assert time.monotonic() < deadline
            time.sleep(0.005)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the campaign and its Dask workers
        proc.wait()
    for _ in range(200):  # let the killed group go before resuming
        try:
            os.killpg(proc.pid, 0)
        except ProcessLookupError:
            break
        time.sleep(0.05)
    done = _chunks(out)
    assert 0 < len(done) < KILL_RUNS // KILL_CHUNK, "not killed mid-way"
    before = {p.name: p.read_bytes() for p in done}
    with pytest.raises(ScenarioError, match="pass --resume"):
        run_campaign(str(spec), out, workers=1)
    run_campaign(str(spec), out, workers=1, resume=True)
    # finished chunks were kept as they were, and the whole matches an uninterrupted run
    assert {p.name: p.read_bytes() for p in done} == before
    assert pq.read_table(out / "results.parquet").equals(
        pq.read_table(reference / "results.parquet")
    )
    assert not list(out.rglob("*.tmp"))
    # a resume with a changed spec is refused
    spec.write_text(spec.read_text().replace("seed = 11", "seed = 12"))
    with pytest.raises(ScenarioError, match="different campaign"):
        run_campaign(str(spec), out, workers=1, resume=True)


def test_resume_of_a_finished_campaign_runs_nothing(reference: Path, tmp_path: Path) -> None:
    import shutil

    out = tmp_path / "copy"
    shutil.copytree(reference, out)
    spec = _spec(tmp_path, runs=KILL_RUNS, chunk=KILL_CHUNK, duration=KILL_DURATION)
    summary = run_campaign(str(spec), out, resume=True)
    assert summary["timing"]["chunks_run"] == 0
    assert pq.read_table(out / "results.parquet").equals(
        pq.read_table(reference / "results.parquet")
    )


def test_wilson_interval() -> None:
    lo, hi = wilson(0, 100)
    assert lo == 0.0 and hi == pytest.approx(0.0370, abs=1e-4)
    lo, hi = wilson(50, 100)
    assert (lo, hi) == pytest.approx((0.4038, 0.5962), abs=1e-4)
    assert wilson(0, 0) == (0.0, 1.0)
    assert math.isclose(
        sum(wilson(30, 100)),
        2 * 0.3 + (wilson(30, 100)[1] - 0.3) - (0.3 - wilson(30, 100)[0]),
        rel_tol=1e-12,
    )


def test_spec_set_table_accepts_nested_and_quoted_keys() -> None:
    base = 'name = "x"\nscenario = "paper"\ncontrollers = ["ppc-rl"]\nruns = 1\n'
    a = parse_spec(base + '[set]\nsim.duration = 5.0\n"link.delay_s" = 0.1\n')
    assert a.set_ == {"sim.duration": 5.0, "link.delay_s": 0.1}


def test_existing_scheduler_gives_the_same_rows(tmp_path: Path) -> None:
    from distributed import LocalCluster

    spec = _spec(tmp_path, duration=4.0)
    plan = load_plan(spec)
    rows = [r for c in range(plan.spec.chunks) for r in worker.run_chunk(plan, c)]
    with LocalCluster(
        n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None
    ) as cluster:
        run_campaign(str(spec), tmp_path / "out", scheduler=cluster.scheduler_address)
    assert pq.read_table(tmp_path / "out" / "results.parquet").equals(worker.rows_table(plan, rows))


def test_unreachable_scheduler_is_one_line_error(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from ppcrl.campaign import runner

    monkeypatch.setattr(runner, "CONNECT_TIMEOUT", "1s")
    with pytest.raises(ScenarioError, match=r"^--scheduler: cannot reach"):
        run_campaign(str(_spec(tmp_path)), tmp_path / "out", scheduler="tcp://127.0.0.1:9")
    assert not (tmp_path / "out").exists()


# ---- reliability: incomplete campaigns, foreign or corrupt chunks, temporaries ------------


def _copy_spec(tmp_path: Path) -> Path:
    return _spec(tmp_path, runs=KILL_RUNS, chunk=KILL_CHUNK, duration=KILL_DURATION)


def test_a_failing_chunk_makes_the_campaign_incomplete_and_resume_finishes_it(
    tmp_path: Path, reference: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from ppcrl.campaign import runner

    real = runner._chunk_task

    def flaky(plan, chunk):  # type: ignore[no-untyped-def]
        if chunk == 3:
            raise RuntimeError("worker lost")
        return real(plan, chunk)

    monkeypatch.setattr(runner, "_chunk_task", flaky)
    out = tmp_path / "out"
    with pytest.raises(CampaignIncomplete, match="incomplete: 9 of 10 chunks") as info:
        run_campaign(str(_copy_spec(tmp_path)), out, workers=2)
    assert info.value.summary["complete"] is False
    assert "**incomplete: 9 of 10 chunks**" in (out / "summary.md").read_text()
    assert len(_results(out)) == 2 * (KILL_RUNS - KILL_CHUNK)
    monkeypatch.setattr(runner, "_chunk_task", real)
    summary = run_campaign(str(_copy_spec(tmp_path)), out, workers=2, resume=True)
    assert summary["complete"] is True and summary["timing"]["chunks_run"] == 1
    assert pq.read_table(out / "results.parquet").equals(
        pq.read_table(reference / "results.parquet")
    )


def test_every_chunk_failing_is_incomplete_not_a_crash(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from ppcrl.campaign import runner

    def broken(plan, chunk):  # type: ignore[no-untyped-def]
        raise RuntimeError("no workers")

    monkeypatch.setattr(runner, "_chunk_task", broken)
    res = CliRunner().invoke(
        app, ["campaign", str(_spec(tmp_path)), "--out", str(tmp_path / "o"), "--workers", "1"]
    )
    assert res.exit_code == 5
    assert res.output.strip().splitlines()[-1] == (
        "error: campaign incomplete: 0 of 6 chunks; rerun with --resume"
    )
    assert "**incomplete: 0 of 6 chunks**" in (tmp_path / "o" / "summary.md").read_text()


def test_corrupt_and_foreign_chunks_are_redone_to_identical_results(
    tmp_path: Path, reference: Path
) -> None:
    import shutil

    out = tmp_path / "copy"
    shutil.copytree(reference, out)
    chunks = out / "chunks"
    (chunks / "chunk-000001.parquet").write_bytes(
        (chunks / "chunk-000001.parquet").read_bytes()[:-300] + b"\0" * 300
    )
    shutil.copy(chunks / "chunk-000002.parquet", chunks / "chunk-000005.parquet")
    other = tmp_path / "other"  # the same campaign with another seed
    spec = _copy_spec(tmp_path)
    other_spec = tmp_path / "other.toml"
    other_spec.write_text(spec.read_text().replace("seed = 11", "seed = 12"))
    run_campaign(str(other_spec), other, workers=2)
    shutil.copy(other / "chunks" / "chunk-000007.parquet", chunks / "chunk-000007.parquet")
    mine = tmp_path / ".mine.tmp"  # a user's file with a temporary-looking name
    (out / ".notes.tmp").write_text("keep me")
    mine.write_text("x")
    summary = run_campaign(str(spec), out, workers=2, resume=True)
    assert summary["timing"]["chunks_run"] == 3
    assert pq.read_table(out / "results.parquet").equals(
        pq.read_table(reference / "results.parquet")
    )
    assert (out / ".notes.tmp").read_text() == "keep me"


def test_a_folder_at_a_chunk_path_is_refused_before_any_run(
    tmp_path: Path, reference: Path
) -> None:
    import shutil

    out = tmp_path / "copy"
    shutil.copytree(reference, out)
    (out / "chunks" / "chunk-000004.parquet").unlink()
    (out / "chunks" / "chunk-000004.parquet").mkdir()
    with pytest.raises(ScenarioError, match="is not a chunk file"):
        run_campaign(str(_copy_spec(tmp_path)), out, workers=1, resume=True)


def test_workers_and_scheduler_are_checked_first(tmp_path: Path) -> None:
    spec = str(_spec(tmp_path))
    with pytest.raises(ScenarioError, match=r"^--workers: must be between 1 and"):
        run_campaign(spec, tmp_path / "a", workers=(os.cpu_count() or 1) + 1)
    with pytest.raises(ScenarioError, match=r"^--scheduler: must look like"):
        run_campaign(spec, tmp_path / "b", scheduler="foo://bar")
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_a_case_axis_applies_each_case_edits_and_checks_them(tmp_path: Path) -> None:
    plan = load_plan("robustness")
    labels = [s.label for s in plan.settings]
    j = labels.index("information=neighbours 45% edge loss 0.2")
    _, _, values, raw = plan.scenario_raw(j)
    assert values["case.information"] == "neighbours 45% edge loss 0.2"
    sc = ppcrl.scenario.load.validate(raw)
    assert sc.communication.information == "neighbours"
    assert sc.link.loss_probability == 0.2 and sc.followers.initial_error_fraction == 0.45
    base = ppcrl.scenario.load.validate(plan.scenario_raw(0)[3])  # the baseline: no edits
    assert base.communication.information == "leader" and base.link.loss_probability == 0.0
    spec = tmp_path / "cases.toml"
    spec.write_text(
        'name = "c"\nscenario = "paper"\ncontrollers = ["ppc-rl"]\nruns = 2\n'
        '[[vary]]\nfield = "case.graph"\n[vary.cases]\nfine = {}\n'
        'cut = { "communication.edges" = [[0, 1], [2, 3]], '
        '"communication.information" = "neighbours" }\n'
    )
    with pytest.raises(ScenarioError, match="UAV 2 is cut off") as err:
        load_plan(spec)
    assert err.value.field == "vary.0.cases.cut"
