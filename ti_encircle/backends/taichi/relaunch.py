"""Launching one kernel many times with the same arguments, without re-binding them each time.

Taichi 1.7.4 binds every argument of a kernel on every call, in Python: about 10-40 us per array
argument (``kernel_impl.launch_kernel``: type checks, ``getlimits``, the shape vector), so that a
kernel of 18 arrays costs 0.2-0.7 ms a launch before it runs, several times its work at 10^3
agents (measured on the 2-core machine, docs/model.md, "Launch strategy"). A per-step launch
calls the same kernel with the same arrays at every step (only the values inside them change),
so :class:`Relaunch` binds them once: it makes one ordinary call, keeps the launch context Taichi
built for it and the compiled kernel, and launches those again. The kernel and the arrays are the
ones an ordinary call would use, so the results are the same bit for bit.

The arrays must stay alive and in place (the handle keeps references to them); a caller that
replaces an array makes a new handle. Where Taichi's internals are not the ones this was written
for, :class:`Relaunch` falls back to ordinary calls.
"""

from __future__ import annotations

__all__ = ["Relaunch"]


class _Capture:
    """Stands in for Taichi's program during one call: forwards everything, and keeps the
    compiled kernel and the launch context of the launch it forwards."""

    def __init__(self, prog):
        self._prog = prog
        self.launched = None

    def launch_kernel(self, data, ctx):
        self.launched = (data, ctx)
        return self._prog.launch_kernel(data, ctx)

    def __getattr__(self, name):
        return getattr(self._prog, name)


class Relaunch:
    """``kernel(*args)`` whose arguments are bound once (see the module docstring).

    Parameters
    ----------
    kernel : Taichi kernel
    args : tuple
        Its arguments; numpy arrays must be C-contiguous (they are passed by address).
    """

    def __init__(self, kernel, args: tuple):
        self.kernel = kernel
        self.args = tuple(args)  # kept alive: the context holds their addresses
        self._handle = None
        self._prog = None

    def __call__(self) -> None:
        if self._handle is not None:
            self._prog.launch_kernel(*self._handle)
            return
        self._first()

    def _first(self) -> None:
        """An ordinary call, keeping what it launched."""
        try:
            import taichi.lang.impl as impl

            runtime = impl.get_runtime()
            prog = runtime.prog
        except Exception:  # noqa: BLE001 - not the Taichi this was written for
            self.kernel(*self.args)
            return
        if getattr(self.kernel, "_primal", None) is None or \
                getattr(self.kernel._primal, "return_type", None) or \
                getattr(self.kernel._primal, "has_print", False):
            self.kernel(*self.args)  # a kernel that returns or prints syncs: not reused
            return
        cap = _Capture(prog)
        runtime.prog = cap
        try:
            self.kernel(*self.args)
        finally:
            runtime.prog = prog
        if cap.launched is not None:
            self._handle, self._prog = cap.launched, prog
