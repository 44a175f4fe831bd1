"""``ti-encircle animate``: its options, and the command that loads a run folder and writes its
animation (:mod:`ti_encircle.plots.animation` draws it)."""

from __future__ import annotations

import math
from pathlib import Path

from ..plots.animation import (DEFAULT_FRAMES, AnimationError, RunView, check_options,
                               default_every, frame_indices, write_animation)

__all__ = ["add_animate_arguments", "run_animate_cli"]


def add_animate_arguments(p) -> None:
    """The options of ``ti-encircle animate``."""
    p.add_argument("run_dir", metavar="RUN_DIR", help="a run folder written by `ti-encircle run`")
    p.add_argument("--out", metavar="FILE", help="FILE.gif (Pillow) or FILE.mp4 (needs ffmpeg); "
                   "default RUN_DIR/animation.gif (animation_member<B>.gif for an ensemble member)")
    p.add_argument("--fps", type=float, default=20.0, help="frames per second (default 20)")
    p.add_argument("--trail", type=float, default=3.0, metavar="SECONDS",
                   help="trail length behind the leader, target and up to 50 followers (default 3 s; 0 none)")
    p.add_argument("--every", type=int, metavar="K",
                   help=f"show every K-th recorded sample (default: at most about {DEFAULT_FRAMES} frames)")
    p.add_argument("--member", type=int, metavar="B", help="the ensemble member to show (default 0)")
    p.add_argument("--collision-radius", type=float, default=None, metavar="R",
                   help="circle agents closer than R m to another (default: the run's own "
                        "contact distance, 2 x vehicle.radius, where it has a vehicle or safety "
                        "section, else off; 0: off)")
    p.add_argument("--dpi", type=int, default=80, help="pixels per inch of the 6 in wide frames (default 80)")


def run_animate_cli(args) -> int:
    """``ti-encircle animate``: load RUN_DIR, write the animation, print what was written."""
    from ..results.load import load

    run_dir = Path(args.run_dir)
    name = "animation.gif" if args.member is None else f"animation_member{args.member}.gif"
    out = Path(args.out) if args.out else run_dir / name
    check_options(out, args.fps, args.every, args.trail)  # before anything is loaded
    from ..results.outpaths import check_output_file

    check_output_file(out, "--out")
    if args.dpi < 10 or args.dpi > 600:
        raise AnimationError(f"--dpi {args.dpi}: choose between 10 and 600")
    if args.collision_radius is not None and not (math.isfinite(args.collision_radius)
                                                  and args.collision_radius >= 0):
        raise AnimationError(f"--collision-radius {args.collision_radius}: must be >= 0 m")
    res = load(run_dir)
    view = RunView.of(res, args.member)
    every = default_every(len(view.t)) if args.every is None else args.every
    n = len(frame_indices(len(view.t), every))

    write_animation(view, out, fps=args.fps, every=every, trail=args.trail,
                    collision_radius=args.collision_radius, dpi=args.dpi)
    print(f"wrote {out}: {n} frames at {args.fps:g} fps (every {every} recorded samples, "
          f"{view.t[min(every, len(view.t) - 1)] - view.t[0]:.3g} s of simulated time a frame), "
          f"{out.stat().st_size / 1e6:.2f} MB")
    return 0
