"""Bad input, end to end through the CLI: exit 2, one line naming the field, nothing written,
and `ppcrl validate X` says ok exactly when `ppcrl run X` would start.

The corpus is tests/data/bad/: each FILE.toml beside FILE.expected, the rule's line
('{path}' stands for the file's path). A run "starts" when it reaches the simulation, which
these tests replace with a sentinel, so none of them simulates anything.
"""

import math
import os
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

import ppcrl.output
from ppcrl.cli import app
from ppcrl.errors import ScenarioError
from ppcrl.scenario import builtin_names, load_scenario

BAD = Path(__file__).parent / "data" / "bad"
runner = CliRunner()


class Started(Exception):
    """Raised where the simulation would begin."""


@pytest.fixture
def no_simulation(monkeypatch: pytest.MonkeyPatch) -> None:
    def started(*args: Any, **kwargs: Any) -> None:
        raise Started

    monkeypatch.setattr(ppcrl.output, "simulate", started)


def _files(prefix: str) -> list[Path]:
    return sorted(BAD.glob(f"{prefix}-*.toml"))


def _one_line_error(res: Any, expected: str) -> None:
    assert res.exit_code == 2, res.output
    assert res.output.splitlines() == [f"error: {expected}"], res.output
    assert "Traceback" not in res.output


def test_the_corpus_is_large_and_each_file_has_its_line() -> None:
    files = sorted(BAD.glob("*"))
    assert len(files) >= 100
    assert len(_files("scenario")) >= 55 and len(_files("campaign")) >= 35
    for f in BAD.glob("*.toml"):
        assert f.with_suffix(".expected").is_file(), f.name


@pytest.mark.parametrize("path", _files("scenario"), ids=lambda p: p.stem)
def test_bad_scenario_run_and_validate_exit_2_naming_the_field(
    path: Path, tmp_path: Path, no_simulation: None
) -> None:
    expected = path.with_suffix(".expected").read_text().strip().replace("{path}", str(path))
    _one_line_error(runner.invoke(app, ["validate", str(path)]), expected)
    out = tmp_path / "sub" / "run"
    _one_line_error(runner.invoke(app, ["run", str(path), "--out", str(out)]), expected)
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("path", _files("campaign"), ids=lambda p: p.stem)
def test_bad_campaign_exits_2_naming_the_field(path: Path, tmp_path: Path) -> None:
    expected = path.with_suffix(".expected").read_text().strip().replace("{path}", str(path))
    res = runner.invoke(app, ["campaign", str(path), "--out", str(tmp_path / "c")])
    _one_line_error(res, expected)
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("name", builtin_names())
def test_validate_ok_exactly_when_run_starts(
    name: str, tmp_path: Path, no_simulation: None
) -> None:
    checked = runner.invoke(app, ["validate", name])
    if checked.exit_code == 0:
        assert checked.output.startswith("ok: "), checked.output
        with pytest.raises(Started):
            runner.invoke(app, ["run", name, "--out", str(tmp_path / "r")], catch_exceptions=False)
    else:  # paper-printed: the printed numbers start outside the funnel
        assert checked.exit_code == 2
        res = runner.invoke(app, ["run", name, "--out", str(tmp_path / "r")])
        assert res.exit_code == 2 and res.output == checked.output
    assert not (tmp_path / "r").exists()


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["--acmi-rate", "abc"], "error: Invalid value for '--acmi-rate': "),
        (["--acmi-rate", "inf"], "error: --acmi-rate: must be > 0 and finite"),
        (["--acmi-rate", "1e-310"], "error: --acmi-rate: must give at least one frame over"),
        (["--acmi-rate", "nan"], "error: --acmi-rate: must be > 0 and finite"),
        (["--bogus"], "error: No such option: --bogus"),
        (["--controller", "[red]x"], "error: --controller: must be one of"),
        (["--set", "sim.log_every=[[[[[[[[[[[[[[[[[[1]]]]]]]]]]]]]]]]]]"], "error: --set: value"),
    ],
)
def test_bad_options_one_line_exit_2_nothing_written(
    args: list[str], expected: str, tmp_path: Path, no_simulation: None
) -> None:
    res = runner.invoke(app, ["run", "paper", *args, "--out", str(tmp_path / "r")])
    assert res.exit_code == 2 and res.output.startswith(expected), res.output
    assert len(res.output.splitlines()) == 1
    assert not list(tmp_path.iterdir())


def test_out_errors_are_caught_before_the_run(tmp_path: Path, no_simulation: None) -> None:
    a_file = tmp_path / "file"
    a_file.write_text("mine")
    dangling = tmp_path / "link"
    dangling.symlink_to(tmp_path / "nowhere")
    cases = {
        a_file: "exists and is not a folder",
        a_file / "below": "is not a directory",
        tmp_path / ("x" * 300): "cannot be written (File name too long)",
        dangling: "is a dangling symbolic link",
        dangling / "below": "is a dangling symbolic link",
    }
    before = sorted(tmp_path.iterdir())
    for out, rule in cases.items():
        res = runner.invoke(app, ["run", "paper", "--out", str(out)])
        assert res.exit_code == 2, (out, res.output)
        assert res.output.startswith("error: --out: ") and rule in res.output, res.output
        assert len(res.output.splitlines()) == 1
    assert sorted(tmp_path.iterdir()) == before and a_file.read_text() == "mine"


def test_an_unwritable_parent_is_refused(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, no_simulation: None
) -> None:
    real = os.access
    monkeypatch.setattr(
        os, "access", lambda p, mode: False if Path(p) == tmp_path else real(p, mode)
    )
    res = runner.invoke(app, ["run", "paper", "--out", str(tmp_path / "a" / "b")])
    assert res.exit_code == 2 and res.output.strip() == f"error: --out: {tmp_path} is not writable"
    assert not list(tmp_path.iterdir())


def test_memory_preflight_rejects_what_cannot_fit(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, no_simulation: None
) -> None:
    from ppcrl.engine import preflight

    monkeypatch.setattr(preflight, "available_memory", lambda: 10**9)
    args = ["paper", "--set", "sim.duration=7200"]
    res = runner.invoke(app, ["validate", *args])
    assert res.exit_code == 2 and len(res.output.splitlines()) == 1
    assert res.output.startswith("error: scenario: needs about 1.9 GB of memory (720001 samples")
    assert "more than the 1.0 GB free here; raise sim.log_every" in res.output
    res = runner.invoke(app, ["run", *args, "--out", str(tmp_path / "r")])
    assert res.exit_code == 2 and not list(tmp_path.iterdir())
    ok = runner.invoke(app, ["validate", *args, "--set", "sim.log_every=100"])
    assert ok.exit_code == 0, ok.output


# ---- property-based: every value anywhere is a Scenario or one clear line ----------------

FIELDS = [
    "sim.dt",
    "sim.duration",
    "sim.seed",
    "sim.log_every",
    "sim.separation_every",
    "leader.position",
    "leader.speed",
    "leader.course_deg",
    "funnel.mu0",
    "funnel.mu_inf",
    "funnel.rho",
    "controller.c",
    "controller.k_a",
    "controller.rbf.nodes",
    "controller.rbf.width",
    "envelope.speed_max",
    "wind.constant",
    "sensors.noise_sigma_m",
    "link.loss_probability",
    "actuators.speed_max",
    "origin.altitude_m",
    "name",
    "description",
    "followers.uavs.0.offset",
    "followers.uavs.0.pitch_deg",
    "followers.uavs.0.critic_w0",
]

SCALARS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.booleans(),
    st.text(max_size=8),
)
VALUES = st.one_of(SCALARS, st.lists(SCALARS, max_size=4))


def _finite_except_limits(obj: Any, path: str = "") -> None:
    if isinstance(obj, dict):
        for k, v in obj.items():
            _finite_except_limits(v, f"{path}.{k}" if path else k)
    elif isinstance(obj, list):
        for v in obj:
            _finite_except_limits(v, path)
    elif isinstance(obj, float) and not math.isfinite(obj):
        # only the limits whose default ∞ means "none" may be infinite
        limits = ("actuators.", "plant.", "leader.course_accel", "leader.pitch_slew")
        assert path.startswith(limits) and obj == math.inf, path
    elif isinstance(obj, int) and not isinstance(obj, bool):
        assert abs(obj) < 2**63, path
    elif isinstance(obj, str):
        assert obj.isprintable() and "\\" not in obj, path


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.dictionaries(st.sampled_from(FIELDS), VALUES, min_size=1, max_size=3))
def test_any_override_is_a_valid_scenario_or_one_clear_line(overrides: dict[str, Any]) -> None:
    try:
        sc = load_scenario("paper", overrides)
    except ScenarioError as err:
        text = str(err)
        assert "\n" not in text and text.isprintable()
        assert text.split(":")[0], text
        return
    _finite_except_limits(sc.model_dump(mode="python"))
