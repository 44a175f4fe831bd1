"""A lighter source-position note for Taichi's kernel frontend (compile time, not results).

While it turns a kernel's Python into its IR, Taichi builds for every statement a debug note
naming the file, line and source with a caret line under it, word-wrapped by ``textwrap``. For the
engine's large kernels that wrapping alone took about 4 s of every first launch on the 2-core
development machine, cache hit or not (profiled: 20,000 wraps). :func:`install` replaces it with
the same note without the wrapped caret line (file, line, function and the source line), which
is all Taichi's own error messages need. The kernels and their results do not change. If the
Taichi version has no such method, nothing is replaced.

:func:`install_class_check` does the same for a check Taichi makes at every ``@ti.func`` and
``@ti.kernel`` decoration: whether the decorated function is written inside a class. Taichi reads
the decorating frame's source line through ``inspect.getframeinfo``, which looks the frame's
module up by scanning every loaded module (``inspect.getmodule``); with the ~190 decorations of
the engine's kernel modules and the ~1,500 modules of a process that has imported Dask, importing
the kernels took about 2.8 s (0.2 s with the lighter check, measured side by side). The lighter
check reads the same line (the same position rule, through ``linecache``) and applies Taichi's
own patterns to it, so its answer is the same.
"""

from __future__ import annotations

__all__ = ["install", "install_class_check"]

_STATE = {"installed": False, "class_check": False}


def install() -> bool:
    """Replace Taichi's per-statement position note by the lighter one; True if replaced."""
    if _STATE["installed"]:
        return True
    try:
        from taichi.lang.ast import ast_transformer_utils as utils
    except ImportError:  # pragma: no cover - another Taichi layout
        return False
    cls = getattr(utils, "ASTTransformerContext", None)
    original = getattr(cls, "get_pos_info", None)
    if original is None:  # pragma: no cover - another Taichi version
        return False

    def get_pos_info(self, node):
        try:
            line = self.src[node.lineno - 1] if 0 < node.lineno <= len(self.src) else ""
            return (f'File "{self.file}", line {node.lineno + self.lineno_offset}, in '
                    f"{self.func.func.__name__}:\n{line}\n")
        except Exception:  # noqa: BLE001 - fall back to Taichi's own note
            return original(self, node)

    cls.get_pos_info = get_pos_info
    _STATE["installed"] = True
    return True


def install_class_check() -> bool:
    """Replace Taichi's inside-a-class check of its decorators by a lighter one; True if replaced.

    Called before the engine's kernel modules are imported (by :mod:`ti_encircle.backends.taichi`).
    The check answers as Taichi's does: the first source line of the instruction the frame
    ``level_of_class_stackframe`` levels up is executing, matched against Taichi's patterns
    (``class ...`` or ``@...data_oriented``); False where that frame or its source is missing.
    """
    if _STATE["class_check"]:
        return True
    import linecache
    import sys

    try:
        from taichi.lang import kernel_impl
    except ImportError:  # pragma: no cover - another Taichi layout
        return False
    patterns = getattr(kernel_impl, "_KERNEL_CLASS_STACKFRAME_STMT_RES", None)
    if patterns is None or not callable(getattr(kernel_impl, "_inside_class", None)):
        return False  # pragma: no cover - another Taichi version

    def inside_class(level_of_class_stackframe):
        try:
            frame = sys._getframe(level_of_class_stackframe)
            line = _position_line(frame)
            text = linecache.getline(frame.f_code.co_filename, line, frame.f_globals).strip()
            return any(p.match(text) for p in patterns)
        except Exception:  # noqa: BLE001 - Taichi's check answers False on any failure too
            return False

    inside_class.original = kernel_impl._inside_class
    kernel_impl._inside_class = inside_class
    _STATE["class_check"] = True
    return True


def _position_line(frame) -> int:
    """The line ``inspect.getframeinfo`` reports: the start of the current instruction's position,
    else ``frame.f_lineno``."""
    positions = getattr(frame.f_code, "co_positions", None)
    if positions is not None and frame.f_lasti >= 0:
        for k, pos in enumerate(positions()):
            if k == frame.f_lasti // 2:
                if pos[0] is not None:
                    return pos[0]
                break
    return frame.f_lineno
