"""The compile notice: one line on an interactive terminal while a kernel compiles, nothing
elsewhere (tests/pipes/logs) and nothing for a quick compile (an offline-cache hit)."""

from __future__ import annotations

import io
import threading

from ti_encircle.backends.taichi import compile_notice as cn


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

    from ti_encircle.backends.taichi import taichi_frontend

    assert taichi_frontend.install() and taichi_frontend.install()  # idempotent
    ctx = SimpleNamespace(src=["def k():", "    x = 1"], file="k.py", lineno_offset=10,
                          func=SimpleNamespace(func=SimpleNamespace(__name__="k")))
    node = SimpleNamespace(lineno=2)
    note = ASTTransformerContext.get_pos_info(ctx, node)
    assert note == 'File "k.py", line 12, in k:\n    x = 1\n'


def test_lighter_class_check_answers_as_taichis():
    """The decorators' inside-a-class check: same answer as Taichi's own, frame by frame."""
    import taichi as ti
    from taichi.lang import kernel_impl

    from ti_encircle.backends.taichi import taichi_frontend

    assert taichi_frontend.install_class_check() and taichi_frontend.install_class_check()
    new = kernel_impl._inside_class
    old = new.original
    seen = {}

    def probe(fn):  # the frame two levels up from a check called here is where fn is defined
        seen[fn.__name__] = (new(2), old(2))
        return fn

    @probe
    def plain():
        pass

    class Holder:
        @probe
        def method(self):
            pass

    class OneLine: one_line = probe(lambda: None)  # noqa: E701 - the line starts with "class "

    @ti.data_oriented
    class Oriented:
        @probe
        def oriented(self):
            pass

    assert set(seen) == {"plain", "method", "<lambda>", "oriented"}
    assert all(a == b for a, b in seen.values()), seen
    assert seen["<lambda>"] == (True, True) and seen["plain"] == (False, False)
    assert new(10_000) is False and old(10_000) is False  # no such frame
