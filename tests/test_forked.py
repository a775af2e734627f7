"""Work in a forked child (`ppcrl.forked`): results, failures and cancellation."""

import os
import time
from pathlib import Path

import pytest

from ppcrl.forked import CAN_FORK, ChildFailed, Job

forks = pytest.mark.skipif(not CAN_FORK, reason="fork only on Linux")  # CI runs Linux


@forks
def test_the_child_writes_and_join_waits(tmp_path: Path) -> None:
    out = tmp_path / "x.txt"
    job = Job(lambda: out.write_text(str(os.getpid())))
    job.join()
    assert out.read_text() != str(os.getpid())  # written by another process


@forks
def test_a_failure_in_the_child_is_raised_by_join(tmp_path: Path) -> None:
    def fail() -> None:
        raise ValueError("no such figure: fig9")

    with pytest.raises(ChildFailed, match="ValueError: no such figure: fig9"):
        Job(fail).join()


@forks
def test_cancel_stops_the_child_before_it_writes(tmp_path: Path) -> None:
    out = tmp_path / "late.txt"

    def slow() -> None:
        time.sleep(30)
        out.write_text("too late")

    job = Job(slow)
    pid = job._pid
    t0 = time.monotonic()
    job.cancel()
    assert time.monotonic() - t0 < 10  # not waited out: killed and reaped
    time.sleep(0.2)
    assert not out.exists()
    with pytest.raises(ChildProcessError):
        os.waitpid(pid, os.WNOHANG)  # reaped: no such child any more


def test_without_fork_the_work_runs_at_join(tmp_path: Path) -> None:
    seen: list[int] = []
    job = Job(lambda: seen.append(os.getpid()), fork=False)
    assert seen == []
    job.join()
    assert seen == [os.getpid()]
    with pytest.raises(KeyError):
        Job(lambda: {}["x"], fork=False).join()


def test_a_run_folder_is_the_same_forked_or_not(tmp_path: Path, monkeypatch) -> None:
    """The outputs do not depend on which process drew which figure."""
    from ppcrl import forked
    from ppcrl.output import RunOptions, run_to_dir

    opts = RunOptions(acmi=False)
    run_to_dir("paper", tmp_path / "a", overrides=["sim.duration=2"], options=opts)
    monkeypatch.setattr(forked.Job.__init__, "__defaults__", (False,))
    run_to_dir("paper", tmp_path / "b", overrides=["sim.duration=2"], options=opts)
    files = sorted(p.relative_to(tmp_path / "a") for p in (tmp_path / "a").rglob("*.png"))
    assert len(files) == 6
    for f in files:
        assert (tmp_path / "a" / f).read_bytes() == (tmp_path / "b" / f).read_bytes(), f
