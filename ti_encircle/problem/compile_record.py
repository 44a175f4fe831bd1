"""Which kernel instances this machine has compiled, for the time estimate's compile part.

Taichi keeps compiled kernels in its offline cache (``TI_OFFLINE_CACHE_FILE_PATH``, by default
``ticache`` under ``TI_HOME`` or ``~/.cache/taichi``), keyed by a hash of each kernel that Taichi
does not expose. The engine therefore notes each instance it compiles
(:func:`record_compiled`) in ``ti_encircle_compiled.json`` in that folder, under a key made of
the Taichi version and a hash of the kernels' sources (``ti_encircle/backends/taichi/*.py`` and
``ti_encircle/features/*/*.py``): a change to the kernels, another Taichi or an emptied cache makes
every instance ``fresh`` again.
Reading it imports no Taichi. Nothing here ever fails a run: an unwritable cache folder is
silently skipped (the estimate then plans fresh compiles).
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
from collections.abc import Iterable, Sequence
from pathlib import Path

__all__ = ["cache_dir", "kernel_key", "record_compiled", "compiled_on_machine",
           "loaded_instances", "instance_state", "canonical", "RECORD_FILE"]

RECORD_FILE = "ti_encircle_compiled.json"
#: Kernel versions remembered (several checkouts may share one cache).
MAX_KEYS = 16
_KEY: list[str] = []


def cache_dir() -> Path | None:
    """Taichi's offline cache folder, or None where the cache is off (``TI_OFFLINE_CACHE=0``)."""
    if os.environ.get("TI_OFFLINE_CACHE", "").strip() == "0":
        return None
    path = os.environ.get("TI_OFFLINE_CACHE_FILE_PATH")
    if path:
        return Path(path)
    home = os.environ.get("TI_HOME") or os.path.join(os.path.expanduser("~"), ".cache", "taichi")
    return Path(home) / "ticache"


def kernel_key() -> str:
    """The Taichi version and a SHA-256 (16 hex) of the kernel sources, computed once a process."""
    if not _KEY:
        from importlib.metadata import PackageNotFoundError, version

        try:
            ti_version = version("taichi")
        except PackageNotFoundError:  # pragma: no cover
            ti_version = "unknown"
        h = hashlib.sha256()
        pkg = Path(__file__).resolve().parents[1]
        for f in sorted([*pkg.glob("backends/taichi/*.py"), *pkg.glob("features/*/*.py")]):
            h.update(f.relative_to(pkg).as_posix().encode())
            h.update(f.read_bytes())
        _KEY.append(f"taichi-{ti_version}-{h.hexdigest()[:16]}")
    return _KEY[0]


def _read(path: Path) -> dict:
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError, UnicodeDecodeError):
        return {}
    return data if isinstance(data, dict) else {}


def compiled_on_machine() -> dict[str, float]:
    """The instances compiled with the current kernels into the cache, and their compile seconds."""
    d = cache_dir()
    if d is None:
        return {}
    got = _read(d / RECORD_FILE).get(kernel_key(), {})
    return {str(k): float(v) for k, v in got.items() if isinstance(v, (int, float))} if isinstance(got, dict) else {}


def record_compiled(instance: str, seconds: float) -> None:
    """Note that ``instance`` was compiled (taking ``seconds``) into the offline cache.

    The fresh compile's seconds are kept (a later load from the cache does not replace them).
    """
    d = cache_dir()
    if d is None:
        return
    instance = canonical(instance)
    try:
        d.mkdir(parents=True, exist_ok=True)
        path = d / RECORD_FILE
        data = _read(path)
        key = kernel_key()
        mine = data.get(key) if isinstance(data.get(key), dict) else {}
        mine[instance] = max(float(seconds), float(mine.get(instance, 0.0) or 0.0))
        others = [k for k in data if k != key and isinstance(data[k], dict)][-(MAX_KEYS - 1):]
        data = {**{k: data[k] for k in others}, key: mine}  # the latest kernel versions
        tmp = path.with_name(f".{RECORD_FILE}.{os.getpid()}.tmp")
        tmp.write_text(json.dumps(data, indent=1, sort_keys=True))
        os.replace(tmp, path)
    except OSError:
        pass


def canonical(instance: str) -> str:
    """The instance a name stands for: the fused loop's ``explicit-P-push`` is its full instance
    ``explicit-P-full`` (one kernel; only the per-step launch has a lean proximity kernel)."""
    if instance.startswith("explicit-") and instance.endswith("-push"):
        return instance[: -len("push")] + "full"
    return instance


def loaded_instances() -> list[str]:
    """The instances compiled in this process (none unless the engine has run)."""
    eng = sys.modules.get("ti_encircle.backends.taichi.engine")
    if eng is None:
        return []
    return sorted({canonical(i) for i in getattr(eng, "_TI_STATE", {}).get("compiled", ())})


def instance_state(instances: Iterable[str], compiled: Sequence[str] | None = None) -> dict[str, str]:
    """``{instance: "loaded" | "cached" | "fresh"}``: held by this process (``compiled``, default
    :func:`loaded_instances`), in the offline cache, or to compile from scratch."""
    here = {canonical(i) for i in (loaded_instances() if compiled is None else compiled)}
    disk = {canonical(i) for i in compiled_on_machine()}
    instances = [canonical(i) for i in instances]
    return {i: "loaded" if i in here else "cached" if i in disk else "fresh" for i in instances}
