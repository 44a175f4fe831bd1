"""Pieces several test modules share: tiny sweep cases and a child process's peak memory."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "configs" / "paper.yaml"

#: Overrides of the paper file for tiny chattering-free runs: implicit scheme, dt = 1e-2, 1 s,
#: followers in a seeded box, gains under which every small graph settles.
TINY = {
    "followers.p0": None,
    "followers.init": {"distribution": "uniform_box", "seed": 0},
    "observers.target.alpha": 1.0, "observers.target.beta": 1.0,
    "observers.leader.gamma": 1.0, "observers.leader.kappa": 20.0,
    "integration.scheme": "implicit", "integration.dt": 1e-2, "integration.t_final": 1.0,
    "integration.record_interval": 5,
}

#: Source of ``peak_kb()`` for a child process's script: VmHWM, the peak of this process image
#: (``ru_maxrss`` would carry the parent's peak across exec).
PEAK_KB_SOURCE = '''
import resource

def peak_kb():
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1])
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
'''

#: The feature examples of configs/ (issue 29): file name -> the capability it shows. Each runs
#: for about a minute, so tests/test_configs_examples.py runs them in the slow tier, and
#: tests/test_examples.py leaves them out of its default-tier runs of configs/.
FEATURE_CONFIGS = {
    "avoidance.yaml": "collision avoidance (vehicle radius, safety push)",
    "maneuver.yaml": "a maneuvering target (target.input: circle)",
    "rotation.yaml": "a rotating formation (controller.omega)",
    "communication.yaml": "imperfect communication (noise, delay, packet loss)",
    "ensemble.yaml": "an ensemble of 256 members",
    "swarm_10k.yaml": "10^4 followers",
}


def finished_sweep(d: Path, overrides: dict, counts, keep: bool = False) -> tuple[Path, Path]:
    """Write an experiment over ``followers.count`` (the paper file with ``overrides``) into
    ``d``, run ``ti-encircle sweep`` on it, and return (experiment file, sweep folder)."""
    import yaml

    from ti_encircle.cli.main import main

    exp = d / "e.yaml"
    body = {"base": {"config": str(PAPER), "overrides": overrides},
            "axes": {"followers.count": list(counts)}}
    if keep:
        body["keep"] = "timeseries"
    exp.write_text(yaml.safe_dump(body, sort_keys=False))
    out = d / "out"
    assert main(["sweep", str(exp), "--out", str(out), "--quiet", "--no-figures"]) == 0
    return exp, out
