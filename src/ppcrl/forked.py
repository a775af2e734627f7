"""Work done in a forked child while this process does other work (the run's outputs use
both cores: children draw the figures while this process writes the rest).

On Linux `Job(fn)` forks: the child runs fn() and leaves with os._exit (no atexit
handler, no buffered output flushed twice); its failure comes back as the exception's
type and text through a pipe, and `join()` raises it as `ChildFailed`. Elsewhere (no
safe fork) fn runs in this process at `join()`. `cancel()` stops and reaps a child that
is no longer wanted, so nothing it would still write outlives the caller's clean-up.

`Standby(ready, work)` forks before its input exists: the child runs ready() at once
(imports, warm caches) while this process computes, then `give(payload)` sends the
payload (pickled, by a writer thread, so this process goes on) and the child runs
work(payload). A child whose parent dies is killed with it (Linux's parent-death signal),
so a child's own children end with it too; that signal follows the thread that forked,
so fork from the thread that will join.
"""

import contextlib
import ctypes
import os
import pickle
import signal
import sys
import threading
from collections.abc import Callable
from typing import Any

#: fork only where it is the platform's safe default (macOS frameworks are not fork-safe)
CAN_FORK = sys.platform.startswith("linux") and hasattr(os, "fork")


class ChildFailed(RuntimeError):
    """The forked child's work raised (its exception type and message), or it was killed."""


class Job:
    """fn running in a child process (see the module); join() or cancel() it exactly once."""

    def __init__(self, fn: Callable[[], object], fork: bool = CAN_FORK) -> None:
        self._fn: Callable[[], object] | None = fn
        self._pid = 0
        self._read = -1
        if not fork:
            return
        read, write = os.pipe()
        parent = os.getpid()
        pid = os.fork()
        if pid == 0:  # the child: never returns
            os.close(read)
            _child(fn, write, parent)
        os.close(write)
        self._fn, self._pid, self._read = None, pid, read

    def join(self) -> None:
        """Wait for the work; raise ChildFailed if it failed."""
        if self._fn is not None:
            fn, self._fn = self._fn, None
            fn()
            return
        status, report = _wait(self._pid, self._read)
        self._pid = 0  # reaped: an interruption before this line leaves it to cancel()
        _check(status, report)

    def cancel(self) -> None:
        """Stop the work if it is still running, and reap the child."""
        self._fn = None
        if self._pid:
            _kill(self._pid, self._read)
            self._pid = 0


class Standby:
    """work(payload) in a child forked now, which runs ready() while it waits for the
    payload (see the module); give() at most once, then join() or cancel() exactly once."""

    def __init__(
        self, ready: Callable[[], object], work: Callable[[Any], object], fork: bool = CAN_FORK
    ) -> None:
        self._local: tuple[Callable[[], object], Callable[[Any], object]] | None = None
        self._payload: tuple[Any] | None = None
        self._writer: threading.Thread | None = None
        self._pid = 0
        if not fork:
            self._local = (ready, work)
            return
        task_read, self._task = os.pipe()
        self._read, back = os.pipe()
        parent = os.getpid()
        pid = os.fork()
        if pid == 0:  # the child: never returns
            os.close(self._task)
            os.close(self._read)

            def run() -> None:
                ready()
                with os.fdopen(task_read, "rb") as task:
                    data = task.read()
                if data:  # nothing came: the parent gave up, so there is nothing to do
                    work(pickle.loads(data))

            _child(run, back, parent)
        os.close(task_read)
        os.close(back)
        self._pid = pid

    def give(self, payload: Any) -> None:
        """Hand the child its payload (pickled; sent by a thread, so this returns at once)."""
        if self._local is not None:
            self._payload = (payload,)
            return
        data = pickle.dumps(payload, protocol=pickle.HIGHEST_PROTOCOL)
        self._writer = threading.Thread(target=_send, args=(self._task, data), daemon=True)
        self._writer.start()

    def join(self) -> None:
        """Wait for the work; raise ChildFailed if ready or work failed."""
        if self._local is not None:
            (ready, work), self._local = self._local, None
            ready()
            if self._payload is not None:
                work(self._payload[0])
            return
        self._close_task()
        status, report = _wait(self._pid, self._read)
        self._pid = 0
        _check(status, report)

    def cancel(self) -> None:
        """Stop the child (and, through the parent-death signal, what it forked); reap it."""
        self._local = None
        if self._pid:
            with contextlib.suppress(ProcessLookupError):
                os.kill(self._pid, signal.SIGKILL)
            self._close_task()
            _kill(self._pid, self._read)
            self._pid = 0

    def _close_task(self) -> None:
        if self._writer is not None:
            self._writer.join()  # done, or ended by the broken pipe of a killed child
        elif self._task >= 0:
            os.close(self._task)
        self._task = -1


def _send(fd: int, data: bytes) -> None:
    """Write data to fd and close it; a child that is gone ends it early (BrokenPipeError)."""
    view = memoryview(data)
    try:
        while view:
            view = view[os.write(fd, view) :]
    except BrokenPipeError:
        pass
    finally:
        os.close(fd)


def _child(fn: Callable[[], object], report: int, parent: int) -> None:
    """In a forked child of `parent`: run fn, write its failure to `report`, leave with
    os._exit."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    code = 0
    try:
        # killed with its parent (PR_SET_PDEATHSIG = 1), so no orphan writes on
        ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL))
        if os.getppid() != parent:  # the parent died before the line above
            os._exit(1)
        fn()
    except BaseException as err:  # reported to the parent, which raises it
        os.write(report, f"{type(err).__name__}: {err}".encode()[:4000])
        code = 1
    finally:
        os._exit(code)


def _wait(pid: int, read: int) -> tuple[int, bytes]:
    """Read the child's report to its end, reap it, close `read`: (wait status, report)."""
    chunks = []
    while chunk := os.read(read, 4096):
        chunks.append(chunk)
    _, status = os.waitpid(pid, 0)
    os.close(read)
    return status, b"".join(chunks)


def _check(status: int, report: bytes) -> None:
    """ChildFailed if the wait status says the child failed (its report as the message)."""
    if os.WIFSIGNALED(status):
        raise ChildFailed(f"ended by signal {os.WTERMSIG(status)}")
    if os.WEXITSTATUS(status) != 0:
        raise ChildFailed(report.decode(errors="replace") or "failed")


def _kill(pid: int, read: int) -> None:
    """Kill and reap the child, close `read`; each step may have been done already (a
    join interrupted half-way)."""
    with contextlib.suppress(ProcessLookupError):  # it has just ended
        os.kill(pid, signal.SIGKILL)
    with contextlib.suppress(ChildProcessError):
        os.waitpid(pid, 0)
    with contextlib.suppress(OSError):
        os.close(read)
