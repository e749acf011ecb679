"""A guard for the envs' stepping methods: no use after ``close()``, and no two threads in
one env at once (an env's ``MjData`` and records are not thread-safe; stepping one from
two threads corrupted MuJoCo's data or crashed the process)."""

from __future__ import annotations


class CallGuard:
    """``with guard("step"):`` around an env method. Detection of a second thread is
    best-effort (a flag, not a lock, so the env still pickles and deep-copies), and it
    catches the overlap that matters: the one during the kernel call, which releases the
    GIL. A plain context manager (not ``contextlib.contextmanager``, whose generator costs
    a few µs of every step)."""

    def __init__(self, owner: str):
        self.owner, self.closed, self._busy = owner, False, False
        self._method = ""

    def __call__(self, method: str) -> CallGuard:
        self._method = method
        return self

    def __enter__(self) -> None:
        if self.closed:
            raise RuntimeError(f"{self.owner}.{self._method}() after close(); make a new env")
        if self._busy:
            raise RuntimeError(
                f"{self.owner}.{self._method}() while another call is running: an env serves "
                f"one thread at a time (give each thread its own env)")
        self._busy = True

    def __exit__(self, *exc_info: object) -> None:
        self._busy = False
