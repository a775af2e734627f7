"""Work done in a forked child while this process does other work (the run's outputs use
both cores: the child draws some figures while this process writes the rest).

On Linux `Job(fn)` forks: the child runs fn() and leaves with os._exit (no atexit
handler, no buffered output flushed twice); its failure comes back as the exception's
type and text through a pipe, and `join()` raises it as `ChildFailed`. Elsewhere (no
safe fork) fn runs in this process at `join()`. `cancel()` stops and reaps a child that
is no longer wanted, so nothing it would still write outlives the caller's clean-up.
"""

import contextlib
import os
import signal
import sys
from collections.abc import Callable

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
        pid = os.fork()
        if pid == 0:  # the child: never returns
            os.close(read)
            signal.signal(signal.SIGINT, signal.SIG_DFL)
            signal.signal(signal.SIGTERM, signal.SIG_DFL)
            code = 0
            try:
                fn()
            except BaseException as err:  # reported to the parent, which raises it
                os.write(write, f"{type(err).__name__}: {err}".encode()[:4000])
                code = 1
            finally:
                os._exit(code)
        os.close(write)
        self._fn, self._pid, self._read = None, pid, read

    def join(self) -> None:
        """Wait for the work; raise ChildFailed if it failed."""
        if self._fn is not None:
            fn, self._fn = self._fn, None
            fn()
            return
        chunks = []
        while chunk := os.read(self._read, 4096):
            chunks.append(chunk)
        os.close(self._read)
        _, status = os.waitpid(self._pid, 0)
        self._pid = 0
        if os.WIFSIGNALED(status):
            raise ChildFailed(f"ended by signal {os.WTERMSIG(status)}")
        if os.WEXITSTATUS(status) != 0:
            raise ChildFailed(b"".join(chunks).decode(errors="replace") or "failed")

    def cancel(self) -> None:
        """Stop the work if it is still running, and reap the child."""
        self._fn = None
        if self._pid:
            with contextlib.suppress(ProcessLookupError):  # it has just ended
                os.kill(self._pid, signal.SIGKILL)
            os.waitpid(self._pid, 0)
            os.close(self._read)
            self._pid = 0
