"""examples/quickstart.ipynb runs from start to end (nbclient; else its code cells as a script)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOK = ROOT / "examples" / "quickstart.ipynb"


def test_the_notebook_runs(tmp_path, monkeypatch):
    pytest.importorskip("pandas")
    pytest.importorskip("xarray")
    pytest.importorskip("yaml")
    monkeypatch.chdir(NOTEBOOK.parent)
    try:
        import nbclient
        import nbformat
        from jupyter_client.kernelspec import NoSuchKernel  # noqa: F401
    except ImportError:
        nbclient = None
    if nbclient is not None:
        nb = nbformat.read(NOTEBOOK, as_version=4)
        env_path = os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH", "")) if p)
        monkeypatch.setenv("PYTHONPATH", env_path)
        client = nbclient.NotebookClient(nb, timeout=600, kernel_name="python3",
                                         resources={"metadata": {"path": str(NOTEBOOK.parent)}})
        client.execute()
        outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
        assert not [o for o in outputs if o.get("output_type") == "error"]
        images = [o for o in outputs if "image/png" in o.get("data", {})]
        assert len(images) >= 6  # the four run figures, the compare and the sweep
        assert any("<script" in o.get("data", {}).get("text/html", "") for o in outputs)  # the player
    else:  # no Jupyter: the code cells, in order, as one script
        cells = json.loads(NOTEBOOK.read_text())["cells"]
        source = "\n\n".join("".join(c["source"]) for c in cells if c["cell_type"] == "code")
        exec(compile(source, str(NOTEBOOK), "exec"), {"__name__": "__notebook__"})
