"""Sweeps, compare and ensembles on a real Dask cluster (LocalCluster of 2 worker processes).

The cases are tiny (implicit scheme, 1 s at dt = 1e-2); most of the time goes into starting the
worker processes and compiling Taichi's kernels once in each. One test runs in the default
suite (the rows equal the in-process run's); the others -- a worker killed mid-sweep, a case that
kills every worker it runs on, an interrupted driver that resumes, a separately started
``dask scheduler`` with two ``dask worker`` processes -- are marked slow (``pytest -m slow``).
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

distributed = pytest.importorskip("distributed")

from ti_encircle import load_config, simulate  # noqa: E402
from ti_encircle.studies import sweep  # noqa: E402
from ti_encircle.studies.compare import build_runs, parse_topologies, run_compare  # noqa: E402
from ti_encircle.studies.ensemble_split import simulate_split  # noqa: E402
from ti_encircle.studies.executors import CaseSpec, DaskExecutor, InProcessExecutor  # noqa: E402

pytestmark = pytest.mark.distributed

from helpers import PAPER, ROOT, TINY
WALL = ("wall_time.compile_s", "wall_time.run_s", "wall_time.total_s")


def _experiment(tmp_path: Path, counts=(4, 6, 8), t_final=1.0) -> Path:
    body = {"base": {"config": str(PAPER), "overrides": {**TINY, "integration.t_final": t_final}},
            "axes": {"topology.kind": ["ring", "path"], "followers.count": list(counts)}}
    path = tmp_path / "exp.yaml"
    path.write_text(yaml.safe_dump(body, sort_keys=False), encoding="utf-8")
    return path


def _sweep(exp: Path, out: Path, executor=None) -> dict:
    e = sweep.load_experiment(exp)
    cases = sweep.build_cases(e, exp)
    return sweep.run_sweep(e, exp, cases, out, quiet=True, figures=False, executor=executor)


def _strip(rows):
    return [{k: v for k, v in r.items() if k not in WALL} for r in rows]


def _rows(out: Path) -> list[dict]:
    return json.loads((out / "results.json").read_text())["rows"]


@pytest.fixture(scope="module")
def cluster():
    """One LocalCluster of 2 single-threaded worker processes for the module's tests."""
    ex = DaskExecutor(workers=2)
    ex.start()
    yield ex
    ex.close()


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The in-process sweep of the tiny experiment."""
    tmp = tmp_path_factory.mktemp("ref")
    exp = _experiment(tmp)
    return exp, _sweep(exp, tmp / "out")["rows"]


def test_rows_equal_the_in_process_run(cluster, reference, tmp_path):
    exp, ref = reference
    res = _sweep(exp, tmp_path / "out", executor=cluster)
    assert res["ran"] == 6 and not res["failed"]
    assert _strip(res["rows"]) == _strip(ref)
    assert _strip(_rows(tmp_path / "out")) == _strip(ref)  # one row per case, on disk
    # Taichi was initialised and the kernels compiled once per worker process, not per case
    assert sum(r["wall_time.compile_s"] > 0 for r in res["rows"]) <= 2
    # and the outcomes say where they ran: the two worker processes
    specs = [CaseSpec(c.key, "sweep_case", c.config.to_dict(), cost=3e6)
             for c in sweep.build_cases(sweep.load_experiment(exp), exp)]
    workers = {o.worker for o in cluster.run(specs)}
    assert len(workers) == 2 and all("pid" in w for w in workers)


@pytest.mark.slow
def test_compare_and_a_split_ensemble_equal_the_in_process_run(cluster):
    specs = parse_topologies("ring,watts_strogatz:k=2,p=0.3,star")
    sets = [f"{k}={json.dumps(v)}" for k, v in TINY.items() if k != "followers.p0"]
    runs = build_runs(None, specs, 6, None, 2, sets)
    here = run_compare(runs, executor=InProcessExecutor())
    table_here = json.loads(json.dumps(here.table))
    rows_here = [dict(r.row) for r in here.runs]
    there = run_compare(build_runs(None, specs, 6, None, 2, sets), executor=cluster)
    drop = ("wall_time.run_s", "wall_time.compile_s")
    assert [{k: v for k, v in r.row.items() if k not in drop} for r in there.runs] == \
        [{k: v for k, v in r.items() if k not in drop} for r in rows_here]
    assert [t["topology"] for t in there.table] == [t["topology"] for t in table_here]
    for a, b in zip(there.runs, here.runs):
        np.testing.assert_array_equal(a.leader_error_max, b.leader_error_max)

    cfg = load_config(PAPER, ["ensemble={size: 9, seed: 4, perturb: {observer_error: [0.1, 100.0]}}",
                              "integration.scheme=implicit", "integration.dt=1e-2",
                              "integration.t_final=1.0"])
    whole = simulate(cfg)
    split = simulate_split(cfg, cluster)
    np.testing.assert_array_equal(split.agents, whole.agents)
    skip = ("wall_time", "agent_steps_per_s")
    assert {k: v for k, v in split.summary.items() if k not in skip} == \
        {k: v for k, v in whole.summary.items() if k not in skip}


def _busy_worker_pid(client, timeout=120.0):
    """The pid of a worker while it is running a case, polled."""
    pids = client.run(os.getpid)
    t0 = time.time()
    while time.time() - t0 < timeout:
        for addr, tasks in client.processing().items():
            if tasks and addr in pids:
                return pids[addr]
        time.sleep(0.02)
    raise AssertionError("no worker ever ran a case")


@pytest.mark.slow
def test_a_worker_killed_mid_sweep_loses_nothing(cluster, reference, tmp_path):
    exp, ref = reference
    out = tmp_path / "out"
    killed = {}

    def killer():
        # wait until the sweep has saved a row and a worker is busy with another case
        t0 = time.time()
        while not (out / "results.json").exists() or not _rows(out):
            if time.time() - t0 > 300:
                return
            time.sleep(0.02)
        pid = _busy_worker_pid(cluster.client)
        os.kill(pid, signal.SIGKILL)
        killed["pid"] = pid
        killed["rows_then"] = len(_rows(out))

    th = threading.Thread(target=killer, daemon=True)
    th.start()
    res = _sweep(exp, out, executor=cluster)
    th.join(timeout=5)
    assert killed, "the worker was not killed during the sweep"
    assert killed["rows_then"] < 6
    assert not res["failed"] and res["ran"] == 6
    assert _strip(_rows(out)) == _strip(ref)  # its cases were redone: nothing lost or duplicated
    cluster.client.wait_for_workers(2, timeout=120)  # the nanny restarted it


@pytest.mark.slow
def test_a_case_that_kills_every_worker_is_reported_failed(cluster):
    def die(config):  # pickled by value: the worker process exits hard, like an OOM kill
        os._exit(3)

    def fine(config):
        return config["x"] * 2

    specs = [CaseSpec("dies", die, {}, cost=1.0), CaseSpec("a", fine, {"x": 1}, cost=1.0),
             CaseSpec("b", fine, {"x": 2}, cost=1.0)]
    out = {o.key: o for o in cluster.run(specs)}
    assert out["a"].value == 2 and out["b"].value == 4
    assert not out["dies"].ok and out["dies"].error_type == "WorkerDied"
    assert "died each time it was tried" in out["dies"].error
    cluster.client.wait_for_workers(2, timeout=120)


def _cli(*args, **kw):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.Popen([sys.executable, "-m", "ti_encircle.cli", *args], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


@pytest.mark.slow
def test_an_interrupted_distributed_sweep_resumes(reference, tmp_path):
    exp, ref = reference
    exp2 = _experiment(tmp_path, counts=(4, 6, 8, 10, 12, 14))  # 12 cases, the first 6 as ref's
    out = tmp_path / "out"
    proc = _cli("sweep", str(exp2), "--out", str(out), "--workers", "2", "--no-figures")
    t0 = time.time()
    while not (out / "results.json").exists() or len(_rows(out)) < 2:
        assert proc.poll() is None, proc.communicate()
        assert time.time() - t0 < 300
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)  # as a scheduler's kill would
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "run the same command again to resume" in err
    saved = _rows(out)
    assert 2 <= len(saved) < 12 and all(r["status"] == "ok" for r in saved)
    assert len({r["case_key"] for r in saved}) == len(saved)
    proc = _cli("sweep", str(exp2), "--out", str(out), "--workers", "2", "--no-figures")
    stdout, err = proc.communicate(timeout=600)
    assert proc.returncode == 0, err
    assert f"ran {12 - len(saved)}, skipped {len(saved)}" in stdout
    rows = _rows(out)
    assert [r["case_index"] for r in rows] == list(range(12))
    assert len({r["case_key"] for r in rows}) == 12
    by_key = {r["case_key"]: r for r in _strip(rows)}
    for r in _strip(ref):  # the shared cases equal the in-process run's
        assert by_key[r["case_key"]] == {**r, "case_index": by_key[r["case_key"]]["case_index"]}
    for r in saved:  # the rows saved before the interrupt were kept, not rerun
        assert {k: v for k, v in r.items()} == next(x for x in rows if x["case_key"] == r["case_key"])


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.slow
def test_a_separately_started_scheduler_and_two_workers(reference, tmp_path):
    """docs/distributed.md's cluster recipe on loopback: dask scheduler, two dask worker, --scheduler."""
    exp, ref = reference
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    dask = [sys.executable, "-m", "dask"]
    procs = [subprocess.Popen([*dask, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard"], env=env, stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)]
    try:
        for _ in range(2):
            procs.append(subprocess.Popen(
                [*dask, "worker", address, "--nthreads", "1", "--host", "127.0.0.1",
                 "--no-dashboard"], env={**env, "TI_CPU_MAX_NUM_THREADS": "1"},
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        from distributed import Client

        with Client(address, timeout=60) as c:
            c.wait_for_workers(2, timeout=120)
        out = tmp_path / "out"
        proc = _cli("sweep", str(exp), "--out", str(out), "--scheduler", address, "--no-figures")
        stdout, err = proc.communicate(timeout=600)
        assert proc.returncode == 0, err
        assert _strip(_rows(out)) == _strip(ref)
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()


def test_an_unreachable_scheduler_is_a_clear_error():
    from ti_encircle.studies.executors import ClusterError

    ex = DaskExecutor(scheduler=f"tcp://127.0.0.1:{_free_port()}", connect_timeout=2)
    with pytest.raises(ClusterError, match="cannot reach a Dask scheduler"):
        list(ex.run([CaseSpec("k", "sweep_case", {})]))
    ex.close()


@pytest.mark.slow
def test_a_case_on_a_worker_after_others_gives_the_bits_of_a_fresh_process():
    """Issue 28, item 6: a case whose lambda_min(H) comes from ARPACK, run on a Dask worker
    after other such cases, gives the summary and arrays it gives alone in a fresh process."""
    import io

    from determinism_case import OVERRIDES
    from test_determinism import _run

    alone = _run(2050)[0]
    cfgs = [load_config(PAPER, {**OVERRIDES, "followers.count": m}).to_dict()
            for m in (2100, 2080, 2050)]
    specs = [CaseSpec(f"c{m}", "sweep_case", c, (True,), cost=1.0)
             for m, c in zip((2100, 2080, 2050), cfgs)]
    single = DaskExecutor(workers=1)  # one worker: the three cases in one process, in order
    single.start()
    try:
        out = {o.key: o.value for o in single.run(specs)}
    finally:
        single.close()
    summ = out["c2050"]["summary"]
    assert repr(summ["lambda_min_H"]) == alone["lambda_min_H"]
    assert repr(summ["lambda_max_H"]) == alone["lambda_max_H"]
    import hashlib

    with np.load(io.BytesIO(out["c2050"]["timeseries"])) as z:
        for name in ("agents", "u", "s", "final_state"):
            assert hashlib.sha256(z[name].tobytes()).hexdigest() == alone[name], name
