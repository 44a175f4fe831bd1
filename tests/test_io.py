"""ti_encircle.results.files: atomic writes leave the old file or the new one, and no temporary file."""

import json
import math
import os

import pytest

from ti_encircle.results.files import (atomic_output, atomic_write_bytes, atomic_write_text,
                                       write_json)


def test_writes_replace_whole_files_with_ordinary_permissions(tmp_path):
    p = tmp_path / "a.bin"
    assert atomic_write_bytes(p, b"one") == p
    atomic_write_bytes(p, b"two")
    assert p.read_bytes() == b"two"
    assert oct(p.stat().st_mode & 0o777) == oct(0o644)
    atomic_write_text(tmp_path / "t.md", "é\n")
    assert (tmp_path / "t.md").read_bytes() == "é\n".encode()
    write_json(tmp_path / "s.json", {"a": [1, 2.5]})
    assert json.loads((tmp_path / "s.json").read_text()) == {"a": [1, 2.5]}
    assert sorted(os.listdir(tmp_path)) == ["a.bin", "s.json", "t.md"]


def test_a_failed_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path):
    p = tmp_path / "s.json"
    write_json(p, {"ok": 1})
    with pytest.warns(UserWarning, match="bad"):  # strict JSON: NaN written as null, named
        write_json(tmp_path / "n.json", {"bad": math.nan})
    assert json.loads((tmp_path / "n.json").read_text()) == {"bad": None}
    os.unlink(tmp_path / "n.json")
    with pytest.raises(RuntimeError):
        with atomic_output(p) as tmp:
            with open(tmp, "w") as fh:
                fh.write("half")
            raise RuntimeError("interrupted")
    assert json.loads(p.read_text()) == {"ok": 1}
    assert os.listdir(tmp_path) == ["s.json"]


def test_atomic_output_keeps_the_suffix_writers_need(tmp_path):
    with atomic_output(tmp_path / "x.npz", suffix=".npz") as tmp:
        assert tmp.endswith(".npz") and os.path.dirname(tmp) == str(tmp_path)
        assert os.path.basename(tmp).startswith(".x.npz.")
        with open(tmp, "wb") as fh:
            fh.write(b"z")
    assert (tmp_path / "x.npz").read_bytes() == b"z" and os.listdir(tmp_path) == ["x.npz"]
