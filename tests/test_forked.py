"""Work in a forked child (`ppcrl.forked`): results, failures and cancellation."""

import os
import time
from pathlib import Path

import pytest

from ppcrl.forked import CAN_FORK, ChildFailed, Job, Standby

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


def _children() -> set[int]:
    """This process's live children (Linux)."""
    me = os.getpid()
    return {int(p) for p in Path(f"/proc/{me}/task/{me}/children").read_text().split()}


@forks
def test_standby_gets_ready_then_works_on_the_payload(tmp_path: Path) -> None:
    ready, out = tmp_path / "ready.txt", tmp_path / "work.txt"
    job = Standby(lambda: ready.write_text("ready"), lambda p: out.write_text(f"{p['x']}"))
    for _ in range(200):  # it gets ready before any payload is given
        if ready.exists():
            break
        time.sleep(0.05)
    assert ready.read_text() == "ready" and not out.exists()
    job.give({"x": 7, "big": b"\0" * 3_000_000})  # larger than a pipe's buffer
    job.join()
    assert out.read_text() == "7"


@forks
def test_standby_without_a_payload_does_no_work(tmp_path: Path) -> None:
    out = tmp_path / "work.txt"
    job = Standby(lambda: None, lambda p: out.write_text("worked"))
    pid = job._pid
    job.join()
    assert not out.exists()
    assert pid not in _children()


@forks
@pytest.mark.parametrize("where", ["ready", "work"])
def test_a_failure_in_standby_is_raised_by_join(where: str) -> None:
    def fail(*_: object) -> None:
        raise ValueError(f"broken in {where}")

    job = Standby(fail if where == "ready" else lambda: None, fail if where == "work" else print)
    job.give(1)
    with pytest.raises(ChildFailed, match=f"ValueError: broken in {where}"):
        job.join()


@forks
def test_cancelled_standby_takes_its_own_children_with_it(tmp_path: Path) -> None:
    """What the standby child forked dies with it (the parent-death signal): nothing is
    written into a folder after the caller cancelled and cleaned up."""
    out, started = tmp_path / "late.txt", tmp_path / "started.txt"

    def work(_: object) -> None:
        def slow() -> None:
            started.write_text("yes")
            time.sleep(1.5)
            out.write_text("too late")

        Job(slow).join()

    job = Standby(lambda: None, work)
    job.give(None)
    for _ in range(200):
        if started.exists():
            break
        time.sleep(0.05)
    assert started.exists()
    pid = job._pid
    job.cancel()
    assert pid not in _children()
    time.sleep(2.5)  # past the grandchild's write, had it lived
    assert not out.exists()


def test_standby_without_fork_runs_at_join() -> None:
    seen: list[object] = []
    job = Standby(lambda: seen.append("ready"), seen.append, fork=False)
    job.give("payload")
    assert seen == []
    job.join()
    assert seen == ["ready", "payload"]


@forks
def test_a_rejected_run_leaves_no_drawer_behind(tmp_path: Path) -> None:
    from ppcrl.errors import ScenarioError
    from ppcrl.output import run_to_dir

    before = _children()
    with pytest.raises(ScenarioError):
        run_to_dir("paper", tmp_path / "x", overrides=["sim.dt=-1"])
    assert _children() == before
    assert not (tmp_path / "x").exists()


def test_a_run_folder_is_the_same_forked_or_not(tmp_path: Path, monkeypatch) -> None:
    """The outputs do not depend on which process drew which figure, nor on the Result
    having been pickled to the drawer forked before the run (a), shared with a child
    forked after it (b, a time series above PICKLE_MAX_BYTES) or drawn in this process (c)."""
    from ppcrl import drawer, forked, output
    from ppcrl.output import RunOptions, run_to_dir

    opts = RunOptions(acmi=False)
    run = dict(overrides=["sim.duration=2"], options=opts)
    run_to_dir("paper", tmp_path / "a", **run)
    with monkeypatch.context() as m:
        m.setattr(output, "PICKLE_MAX_BYTES", 0)
        run_to_dir("paper", tmp_path / "b", **run)
    monkeypatch.setattr(forked.Job.__init__, "__defaults__", (False,))
    monkeypatch.setattr(drawer.start, "__defaults__", (False,))
    run_to_dir("paper", tmp_path / "c", **run)
    files = sorted(
        p.relative_to(tmp_path / "a")
        for p in (tmp_path / "a").rglob("*")
        if p.suffix in (".png", ".html")
    )
    assert len(files) == 7
    for f in files:
        for other in "bc":
            assert (tmp_path / "a" / f).read_bytes() == (tmp_path / other / f).read_bytes(), f


@forks
def test_a_join_interrupted_while_waiting_leaves_the_child_to_cancel(monkeypatch) -> None:
    """Ctrl-C while join waits: the child is still known, so cancel kills and reaps it."""
    from ppcrl import forked

    job = Job(lambda: time.sleep(30))
    pid = job._pid

    def interrupted(*_: object) -> bytes:
        raise KeyboardInterrupt

    with monkeypatch.context() as m:
        m.setattr(forked.os, "read", interrupted)
        with pytest.raises(KeyboardInterrupt):
            job.join()
    assert pid in _children()
    job.cancel()
    assert pid not in _children()
