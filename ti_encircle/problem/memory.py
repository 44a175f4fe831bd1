"""How much memory a run needs, estimated from its configuration before anything big is built.

:func:`estimate_memory` adds up, from the numbers of the configuration alone (no graph is built):

==========  ====================================================================================
part        what
==========  ====================================================================================
process     the interpreter and its libraries (+ the Taichi runtime on the taichi backend)
graph       the follower graph while it is built and checked: edges estimated from
            ``topology.kind`` and ``topology.params`` (e.g. M(M-1)/2 for complete, p M(M-1)/2
            for erdos_renyi), times the bytes per edge the generator needs (networkx kinds hold
            the graph as Python dicts); a dense eigen-decomposition of H up to 2,000 followers
state       per ensemble member: the double-buffered state (N, 20), gains (N, 18), offsets,
            the problem's copies, the Newton-CG work vectors (N, 72) of the implicit solver
records     per ensemble member: R samples of (target 6, agents N x 6, u and s N x 2, observer
            errors 2 M), float64, and the metrics computed from them
==========  ====================================================================================

The bytes per item are measured peaks (Linux, CPython 3.11, NumPy 2, networkx 3; see
``tests/test_memory.py``, which checks the estimate is within 2x of the measured peak RSS).

:func:`memory_error` compares the estimate with the limit: ``limits.max_memory`` of the
configuration, else the command line's ``--max-memory`` (:func:`limit_override`), else
:data:`DEFAULT_FRACTION` of the memory the machine has available now (:func:`available_memory`).
"""

from __future__ import annotations

import contextlib
import math
import os
import re
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

__all__ = ["MemoryEstimate", "estimate_memory", "grid_bytes", "estimate_edges", "available_memory",
           "parse_size", "format_size", "limit_override", "memory_limit", "memory_error",
           "DEFAULT_FRACTION"]

#: Share of the available memory a run may plan to use without ``--max-memory``.
DEFAULT_FRACTION = 0.9
#: Resident size of the interpreter with numpy, scipy, networkx, pydantic imported (bytes).
PROCESS_BYTES = 100 * 2**20
#: Added by the Taichi runtime (``ti.init`` on the CPU and the compiled kernels), bytes.
TAICHI_BYTES = 100 * 2**20
#: Peak bytes per edge while the graph is generated, checked and turned into CSR arrays.
EDGE_BYTES = {"networkx": 330, "complete": 125, "default": 130}
_NETWORKX_KINDS = ("erdos_renyi", "watts_strogatz", "barabasi_albert")
#: Peak bytes per follower of the graph (degrees, CSR row pointers, positions, pinning).
NODE_BYTES = 200
#: Dense eigen-decomposition of H up to this many followers (as :mod:`ti_encircle.topology`).
DENSE_EIG_MAX = 2000
#: Per-agent, per-member float64 values of state, gains and their copies (explicit scheme).
STATE_VALUES = 3 * 20 + 2 * 18 + 2 * 6
#: Extra per-agent, per-member float64 values of the Newton-CG solve (backends/taichi/observer_solve.py).
NEWTON_VALUES = 72
#: The recording is held once by the backend and once more, in pieces, by the metrics.
RECORD_FACTOR = 1.25
#: Values per follower and record of ``output.observer_components`` (2 observers x 3 levels x 2 axes).
COMPONENT_VALUES = 12.0

_override: list[int] = []


@dataclass
class MemoryEstimate:
    """An estimate of a run's peak memory.

    Attributes
    ----------
    total : float
        Bytes.
    parts : dict of str to float
        ``process``, ``graph``, ``state``, ``records`` (bytes).
    n_edges : float
        Estimated edges of the follower graph.
    n_records : float
        Recorded samples per member.
    batch : int
        Ensemble members.
    keys : dict of str to str
        The configuration key to change for each part.
    """

    total: float
    parts: dict[str, float]
    n_edges: float
    n_records: float
    batch: int
    keys: dict[str, str] = field(default_factory=dict)

    def describe(self) -> str:
        """``"records 11.2 GiB, state 0.1 GiB, ..."``, largest first."""
        return ", ".join(f"{k} {format_size(v)}" for k, v in
                         sorted(self.parts.items(), key=lambda kv: -kv[1]) if v >= 2**20)


def _num(v, default: float) -> float:
    try:
        x = float(v)
    except (TypeError, ValueError, OverflowError):
        return float(default)
    return x if math.isfinite(x) else float(default)


def estimate_edges(kind: str, m: float, params: Mapping[str, Any] | None = None,
                   edges=None) -> float:
    """Expected number of edges of a topology, from its kind and parameters (nothing built).

    Parameters
    ----------
    kind : str
        Topology kind.
    m : float
        Followers M (may be astronomically large: the result is a float).
    params : mapping, optional
        ``topology.params`` as given (invalid values fall back to the defaults).
    edges : sequence, optional
        The explicit edge list of kind ``edges``.

    Returns
    -------
    float
    """
    from ..topology import default_params

    p = dict(params or {})
    pairs = m * (m - 1) / 2.0
    if kind == "ring":
        return m if m > 2 else max(m - 1, 0)
    if kind in ("path", "star"):
        return max(m - 1, 0)
    if kind == "complete":
        return pairs
    if kind == "grid":
        return 2.0 * m
    if kind == "edges":
        return float(len(edges or ()))
    small = int(min(m, 10**6))  # default_params needs an int; its values depend on M gently
    d = default_params(kind, small) if kind in ("erdos_renyi", "watts_strogatz", "barabasi_albert",
                                                "random_geometric") else {}
    if kind == "erdos_renyi":
        prob = _num(p.get("p"), d["p"] if m <= 10**6 else 2.0 * math.log(m) / m)
        return pairs * min(max(prob, 0.0), 1.0)
    if kind == "watts_strogatz":
        return m * _num(p.get("k"), d["k"]) / 2.0
    if kind == "barabasi_albert":
        mm = _num(p.get("m"), d["m"])
        return max(mm * (m - mm), m)
    if kind == "random_geometric":
        if "radius" in p:
            r = _num(p.get("radius"), d["radius"])
        else:
            r = d["radius"] if m <= 10**6 else 1.5 * math.sqrt(2.0 * math.log(m) / (math.pi * m))
        r = min(max(r, 0.0), math.sqrt(2.0))
        # P(|x - y| <= r) for two points uniform in the unit square (r <= 1)
        frac = 1.0 if r >= 1.0 else math.pi * r**2 - 8.0 / 3.0 * r**3 + r**4 / 2.0
        return pairs * min(frac, 1.0)
    return pairs  # unknown kinds: the schema refuses them; assume the worst


def grid_bytes(n_agents: float, batch: float = 1) -> float:
    """Bytes of the proximity grid's buffers (issue #11) for B members of N agents.

    Per member (``backends.taichi.proximity.allocate_workspace``, ``allocate_lists`` and the fused
    kernels' target copy): bucket, order, rank, near_j (int32) and near_d2 (f64), 24 N; the push
    (N, 2) f64, 16 N; the positions' copy and the grid's reference positions (N, 6) f64, 48 N;
    counts and start (int32) over the T buckets, 8 T, T the smallest power of two >= 2 N (up to
    32 N); the per-step launch's neighbour lists at their starting size, 4 (N + 1) + 4 C with
    C = ``LIST_ENTRIES_PER_AGENT`` N (16 N). A crowd whose lists need more grows them during the
    run (4 bytes for each agent of each pair within the search radius plus the skin).
    """
    n = max(float(n_agents), 1.0)
    t = float(1 << max(4, (2 * max(1, int(n)) - 1).bit_length()))
    lists = 4.0 * (n + 1) + 4.0 * max(16.0, 16.0 * n)
    return float(max(batch, 1)) * (88.0 * n + 8.0 * t + lists + 120.0)  # + out, keys, the target


def estimate_memory(n_followers: float, kind: str, params=None, edges=None, *, n_steps: float,
                    record_interval: float, batch: int = 1, backend: str = "taichi",
                    scheme: str = "explicit", solver: str = "newton_cg",
                    observer_components: bool = False, comm_per_member: float = 0.0,
                    proximity: bool = False) -> MemoryEstimate:
    """Peak memory of a run, from the configuration's numbers.

    Parameters
    ----------
    n_followers : float
        M.
    kind, params, edges
        The topology section (see :func:`estimate_edges`).
    n_steps : float
        Outer steps, t_final / dt.
    record_interval : float
        Steps between records.
    batch : int
        Ensemble members B (1 for a single run).
    backend, scheme, solver : str
        ``integration.backend``, ``integration.scheme`` (``auto`` is planned as implicit),
        ``integration.implicit_solver``.
    observer_components : bool
        ``output.observer_components``: 12 more values per follower and record (two observers'
        p, v, a errors in x and y).
    comm_per_member : float
        Bytes per member of the ``communication`` arrays (issue 13,
        :func:`ti_encircle.features.communication.spec.comm_memory_per_member`); 0 without the section.
    proximity : bool
        Proximity measured every step (a ``vehicle`` or ``safety`` section, issue #11): the
        grid's buffers (:func:`grid_bytes`).

    Returns
    -------
    MemoryEstimate
    """
    m = float(n_followers)
    n = m + 1.0
    b = float(max(batch, 1))
    n_edges = estimate_edges(kind, m, params, edges)
    per_edge = EDGE_BYTES["networkx" if kind in _NETWORKX_KINDS else
                          "complete" if kind == "complete" else "default"]
    graph = n_edges * per_edge + m * NODE_BYTES
    if m <= DENSE_EIG_MAX:
        graph = max(graph, 4.0 * m * m * 8.0)  # H dense, eigvalsh work space
    n_rec = math.floor(n_steps / max(record_interval, 1.0)) + 2.0
    # ``auto`` may resolve to the implicit scheme, which is only known once the graph is built:
    # plan for its work space.
    implicit = scheme in ("implicit", "auto")
    if implicit and backend == "numpy":  # the reference colours the graph with networkx
        graph = max(graph, n_edges * EDGE_BYTES["networkx"] + m * NODE_BYTES)
    values = STATE_VALUES + (NEWTON_VALUES if implicit and solver == "newton_cg" else 0)
    state = b * n * values * 8.0
    per_record = 6.0 + 10.0 * n + 2.0 * m + (COMPONENT_VALUES * m if observer_components else 0.0)
    records = RECORD_FACTOR * b * n_rec * per_record * 8.0
    process = PROCESS_BYTES + (TAICHI_BYTES if backend == "taichi" else 0)
    parts = {"process": float(process), "graph": graph, "state": state, "records": records}
    if comm_per_member:  # issue 13: held values, noise, delay ring (the key to change: its own)
        parts["communication"] = b * float(comm_per_member)
    if proximity:  # issue #11: the spatial grid, one per member
        parts["proximity"] = grid_bytes(n, b)
    if scheme == "sampled":  # what each link holds and each agent last sent, a ring slot
        parts["sampled"] = b * ((2.0 * n_edges + m) * 13.0 + n * 25.0) * 8.0  # (docs/sampled.md)
    dense = n_edges > 10 * m
    keys = {"graph": "topology.kind" if dense and kind == "complete" else
            "topology.params" if dense and params else "followers.count",
            "state": "ensemble.size" if b > 1 else "followers.count",
            "records": "ensemble.size" if b > 1 and records / b < 2**30 else
            "integration.record_interval",
            "process": "followers.count", "communication": "communication.delay",
            "sampled": "followers.count",
            "proximity": "followers.count"}
    return MemoryEstimate(sum(parts.values()), parts, n_edges, n_rec, int(b), keys)


def available_memory() -> int | None:
    """Bytes the machine can give a new allocation now (``MemAvailable``, the cgroup limit).

    Returns
    -------
    int or None
        None where it cannot be found out.
    """
    found = []
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    found.append(int(line.split()[1]) * 1024)
                    break
    except (OSError, ValueError, IndexError):
        pass
    try:  # a container's own limit (cgroup v2)
        with open("/sys/fs/cgroup/memory.max") as fh:
            lim = fh.read().strip()
        if lim != "max":
            with open("/sys/fs/cgroup/memory.current") as fh:
                found.append(max(int(lim) - int(fh.read().strip()), 0))
    except (OSError, ValueError):
        pass
    if not found:
        try:
            found.append(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
        except (ValueError, OSError, AttributeError):
            return None
    return min(found)


_UNITS = {"": 1, "b": 1, "k": 1e3, "kb": 1e3, "m": 1e6, "mb": 1e6, "g": 1e9, "gb": 1e9,
          "t": 1e12, "tb": 1e12, "kib": 2**10, "mib": 2**20, "gib": 2**30, "tib": 2**40}
_SIZE = re.compile(r"\s*([0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*([A-Za-z]*)\s*")


def parse_size(value) -> int:
    """Bytes from ``"16GiB"``, ``"500 MB"``, ``"2G"`` (powers of 1000; ``GiB`` of 1024) or a number.

    Parameters
    ----------
    value : str, int or float

    Returns
    -------
    int

    Raises
    ------
    ValueError
        Not a size, or not > 0.
    """
    if isinstance(value, bool):
        raise ValueError("expected a size such as 16GiB, got a boolean")
    if isinstance(value, (int, float)):
        x = float(value)
    else:
        mt = _SIZE.fullmatch(str(value))
        unit = mt.group(2).lower() if mt else None
        if mt is None or unit not in _UNITS:
            raise ValueError(f"expected a size such as 16GiB, 500MB or a number of bytes, got "
                             f"{str(value)[:40]!r}")
        x = float(mt.group(1)) * _UNITS[unit]
    if not (math.isfinite(x) and x > 0):
        raise ValueError(f"a memory size must be > 0, got {value!r}"[:100])
    return int(min(x, 2.0**62))


def format_size(n: float) -> str:
    """``"12.3 GiB"``, ``"850 MiB"``, ``"1.2e+15 GiB"`` for sizes past reason."""
    if n >= 2**40 * 1024:
        return f"{n / 2**30:.2g} GiB"
    for unit, scale in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{int(n)} B"


@contextlib.contextmanager
def limit_override(max_bytes: int | None) -> Iterator[None]:
    """Within the block, runs may plan up to ``max_bytes`` (the CLI's ``--max-memory``).

    It wins over ``limits.max_memory`` of the configuration. ``None``: no change.
    """
    if max_bytes is None:
        yield
        return
    _override.append(int(max_bytes))
    try:
        yield
    finally:
        _override.pop()


def memory_limit(config_limit: int | None = None) -> tuple[int | None, str]:
    """The limit in force and where it comes from.

    Returns
    -------
    limit : int or None
        Bytes (None: unknown, nothing is refused).
    origin : str
    """
    if _override:
        return _override[-1], "--max-memory"
    if config_limit is not None:
        return int(config_limit), "limits.max_memory"
    avail = available_memory()
    if avail is None:
        return None, "unknown"
    return int(DEFAULT_FRACTION * avail), f"{DEFAULT_FRACTION:.0%} of the available memory"


def memory_error(est: MemoryEstimate, config_limit: int | None = None) -> str | None:
    """The message refusing ``est`` under the limit in force, or None when it fits.

    The message starts with the key to change (the largest part's) and says the estimate, the
    available memory, the limit and how to raise it deliberately.
    """
    limit, origin = memory_limit(config_limit)
    if limit is None or est.total <= limit:
        return None
    # the proximity grid is a few integers per agent: never the largest part
    sized = [k for k in ("graph", "state", "records", "communication") if k in est.parts]
    big = max(sized, key=lambda k: est.parts[k])
    if big == "records" and est.total - est.parts["records"] > limit:  # not enough to record less
        big = max((k for k in sized if k != "records"), key=lambda k: est.parts[k])
    avail = available_memory()
    what = {"graph": f"the follower graph (about {est.n_edges:.3g} edges)",
            "state": f"the state of {est.batch:,} member(s)",
            "records": f"the recording ({est.n_records:.3g} samples x {est.batch:,} member(s))",
            "communication": f"the communication arrays of {est.batch:,} member(s) (held values, "
                             "noise, the delay ring)"}[big]
    todo = {"graph": "fewer followers or a sparser topology (kind or topology.params)",
            "state": "fewer followers or a smaller ensemble.size",
            "records": "a larger integration.record_interval, a shorter t_final, a smaller "
                       "ensemble.size or fewer followers",
            "communication": "a shorter communication.delay, a sparser topology, a smaller "
                             "ensemble.size or fewer followers"}[big]
    have = f"{format_size(avail)} available" if avail is not None else "available memory unknown"
    return (f"{est.keys[big]}: this run needs about {format_size(est.total)} ({est.describe()}; "
            f"mostly {what}) but the limit is {format_size(limit)} ({origin}; {have}); use {todo}, "
            f"or raise the limit deliberately with --max-memory SIZE (limits.max_memory in the "
            "config)")
