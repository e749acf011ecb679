"""A guard for the envs' stepping methods: no use after ``close()``, and no two threads in
one env at once (an env's ``MjData`` and records are not thread-safe; stepping one from
two threads corrupted MuJoCo's data or crashed the process)."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager


class CallGuard:
    """``with guard("step"):`` around an env method. Detection of a second thread is
    best-effort (a flag, not a lock, so the env still pickles and deep-copies), and it
    catches the overlap that matters: the one during the kernel call, which releases the
    GIL."""

    def __init__(self, owner: str):
        self.owner, self.closed, self._busy = owner, False, False

    @contextmanager
    def __call__(self, method: str) -> Iterator[None]:
        if self.closed:
            raise RuntimeError(f"{self.owner}.{method}() after close(); make a new env")
        if self._busy:
            raise RuntimeError(
                f"{self.owner}.{method}() while another call is running: an env serves one "
                f"thread at a time (give each thread its own env)")
        self._busy = True
        try:
            yield
        finally:
            self._busy = False
