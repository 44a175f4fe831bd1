"""The compile notice: one line on an interactive terminal while a kernel compiles, nothing
elsewhere (tests/pipes/logs) and nothing for a quick compile (an offline-cache hit)."""

from __future__ import annotations

import io
import threading

from ti_encircle import compile_notice as cn


class _Tty(io.StringIO):
    def isatty(self):
        return True


def test_notice_on_a_terminal_for_a_slow_compile(monkeypatch):
    monkeypatch.setattr(cn, "NOTICE_AFTER_S", 0.01)
    out = _Tty()
    shown = threading.Event()
    real_print = print

    def spy(*args, **kwargs):
        real_print(*args, **kwargs)
        shown.set()

    monkeypatch.setattr("builtins.print", spy)
    with cn.compile_notice("implicit", stream=out):
        assert shown.wait(10.0)  # the compilation is still running when the line appears
    text = out.getvalue()
    assert "compiling the implicit scheme's kernels" in text
    assert "compiled in" in text and text.count("\n") == 2


def test_no_notice_for_a_quick_compile_or_off_a_terminal(monkeypatch):
    out = _Tty()
    with cn.compile_notice("explicit", stream=out):  # returns long before NOTICE_AFTER_S
        pass
    assert out.getvalue() == ""
    monkeypatch.setattr(cn, "NOTICE_AFTER_S", 0.0)
    plain = io.StringIO()  # not a terminal
    with cn.compile_notice("explicit", stream=plain):
        pass
    assert plain.getvalue() == ""


def test_lighter_position_note_keeps_file_line_and_source():
    from types import SimpleNamespace

    from taichi.lang.ast.ast_transformer_utils import ASTTransformerContext

    from ti_encircle import taichi_frontend

    assert taichi_frontend.install() and taichi_frontend.install()  # idempotent
    ctx = SimpleNamespace(src=["def k():", "    x = 1"], file="k.py", lineno_offset=10,
                          func=SimpleNamespace(func=SimpleNamespace(__name__="k")))
    node = SimpleNamespace(lineno=2)
    note = ASTTransformerContext.get_pos_info(ctx, node)
    assert note == 'File "k.py", line 12, in k:\n    x = 1\n'
