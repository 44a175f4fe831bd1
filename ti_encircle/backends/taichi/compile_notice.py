"""A line on an interactive terminal while Taichi compiles a kernel for the first time.

Taichi compiles each kernel once per process; the first process on a machine (an empty offline
cache) compiles from scratch, later ones load the cache. :func:`compile_notice` prints one line
to stderr if the compilation is still running after :data:`NOTICE_AFTER_S` (so a cache hit stays
silent), and only when stderr is a terminal (never in pipes, logs or tests).
"""

from __future__ import annotations

import contextlib
import sys
import threading
import time

__all__ = ["NOTICE_AFTER_S", "compile_notice"]

#: Seconds of compiling after which the notice appears (a cache hit takes about 1-2 s).
NOTICE_AFTER_S = 2.5

_WHAT = {
    "explicit": "the explicit scheme's kernels",
    "implicit": "the implicit scheme's kernels",
    "sampled": "the sampled scheme's kernels",
}


@contextlib.contextmanager
def compile_notice(name: str, stream=None):
    """Context manager around one kernel compilation.

    Parameters
    ----------
    name : str
        Which kernel (``explicit``, ``implicit`` or another label).
    stream : file, optional
        Where the line goes (default ``sys.stderr``); nothing is written unless it is a terminal.
    """
    out = sys.stderr if stream is None else stream
    try:
        interactive = bool(out.isatty())
    except (AttributeError, ValueError):
        interactive = False
    if not interactive:
        yield
        return
    shown = threading.Event()
    t0 = time.perf_counter()

    def show():
        shown.set()
        print(f"ti-encircle: compiling {_WHAT.get(name, name)} (once per machine: later runs load "
              "them from Taichi's offline cache) ...", file=out, flush=True)

    timer = threading.Timer(NOTICE_AFTER_S, show)
    timer.daemon = True
    timer.start()
    try:
        yield
    finally:
        timer.cancel()
        if shown.is_set():
            print(f"ti-encircle: compiled in {time.perf_counter() - t0:.1f} s", file=out, flush=True)
