"""A lighter source-position note for Taichi's kernel frontend (compile time, not results).

While it turns a kernel's Python into its IR, Taichi builds for every statement a debug note
naming the file, line and source with a caret line under it, word-wrapped by ``textwrap``. For the
engine's large kernels that wrapping alone took about 4 s of every first launch on the 2-core
development machine, cache hit or not (profiled: 20,000 wraps). :func:`install` replaces it with
the same note without the wrapped caret line (file, line, function and the source line), which
is all Taichi's own error messages need. The kernels and their results do not change. If the
Taichi version has no such method, nothing is replaced.
"""

from __future__ import annotations

__all__ = ["install"]

_STATE = {"installed": False}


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
