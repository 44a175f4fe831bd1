"""Animations of a run: the agents, the target, the desired ring and its slots moving in the plane.

:func:`write_animation` renders frames through Agg and writes a GIF with Pillow (no system
dependency) or an MP4 through ffmpeg when it is installed; :func:`html_animation` gives a notebook
an HTML5/JS animation. ``ti-encircle animate RUN_DIR`` (:func:`run_animate_cli`) loads a saved run
folder and writes the file.

Every frame draws the agents as one scatter (so 10^4 agents cost one artist; the leader red, the
followers coloured by index, with a colour bar above 10 followers), the target (black square),
the desired ring of radius ``l`` about the target and, up to :data:`MAX_SLOTS` agents, the slots
``p_T + l (cos theta_i, sin theta_i)``, ``theta_i = theta0 + 2 pi i / N`` ((18)-(19), erratum 5)
with the formation's current rotation, trails of the last ``trail`` seconds for the leader and up
to :data:`MAX_TRAILS` followers, and the time stamp. With ``collision_radius`` R > 0, agents
closer than R to another are circled in red and counted (what a physical swarm would have to
avoid). By default R is the run's own contact distance, two vehicle radii (``2 vehicle.radius``),
where the run measures proximity (a ``vehicle`` or ``safety`` section), else 0 (off). Frames are the recorded
samples ``0, K, 2K, ...`` and the last one (:func:`frame_indices`).
"""

from __future__ import annotations

import math
import os
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import TiEncircleError
from ..results.files import atomic_output

__all__ = ["check_options", "MAX_SLOTS", "MAX_TRAILS", "RunView", "frame_indices", "default_every", "render_frames",
           "write_animation", "html_animation", "AnimationError", "DEFAULT_FRAMES"]

#: Slots drawn only up to this many agents (beyond, the ring alone).
MAX_SLOTS = 200
#: Trails drawn for at most this many followers (evenly chosen), beside the leader.
MAX_TRAILS = 50
#: Frames a default ``every`` aims at.
DEFAULT_FRAMES = 200


class AnimationError(TiEncircleError, ValueError):
    """Bad animation options (frame step, fps, output file, member)."""


@dataclass
class RunView:
    """The arrays one animation needs, of a single run or of one ensemble member.

    ``t`` (R,) s; ``target`` (R, 6); ``agents`` (R, N, 6) (agent 0 the leader); ``l`` (m) and
    ``theta0`` (rad) of the controller; ``title`` a one-line description; ``contact`` the run's
    contact distance ``2 vehicle.radius`` (m) where it measures proximity, else 0.
    """

    t: np.ndarray
    target: np.ndarray
    agents: np.ndarray
    l: float
    theta0: float
    title: str
    contact: float = 0.0

    def radius(self, collision_radius: float | None) -> float:
        """The circling radius of an animation: ``collision_radius`` where given (0: off), else
        the run's own contact distance (:attr:`contact`)."""
        return self.contact if collision_radius is None else float(collision_radius)

    @classmethod
    def of(cls, res, member: int | None = None) -> "RunView":
        """The view of a :class:`SimulationResult`, or of member ``member`` of an ensemble."""
        c = res.config.controller
        integ = res.config.integration
        batched = res.agents.ndim == 4
        if batched:
            size = res.agents.shape[0]
            b = 0 if member is None else int(member)
            if not 0 <= b < size:
                raise AnimationError(f"--member {member}: the ensemble has members 0..{size - 1}")
            target, agents = res.target[b], res.agents[b]
            who = f"member {b} of {size}, "
        else:
            if member not in (None, 0):
                raise AnimationError(f"--member {member}: this run is not an ensemble (it has one member)")
            target, agents, who = res.target, res.agents, ""
        m = agents.shape[1] - 1
        # the scheme that ran (``auto`` resolved), as the summary says
        scheme = getattr(res, "scheme_label", None) or integ.scheme
        title = f"{who}{m} followers, {res.topology.kind}, {scheme}"
        from ..features.proximity.config import proximity_spec

        spec = proximity_spec(res.config)  # the run's own vehicles: 2 vehicle.radius
        contact = 0.0 if spec is None else float(spec.collision_distance)
        return cls(np.asarray(res.t), np.asarray(target), np.asarray(agents), float(c.l),
                   float(c.theta0), title, contact)


def default_every(n_samples: int, frames: int = DEFAULT_FRAMES) -> int:
    """The sample step that gives at most about ``frames`` frames."""
    return max(1, math.ceil((n_samples - 1) / max(1, frames - 1)))


def frame_indices(n_samples: int, every: int) -> np.ndarray:
    """Recorded samples shown: ``0, every, 2 every, ...`` and the last sample, shape (F,)."""
    if every < 1:
        raise AnimationError(f"--every {every}: the frame step must be a whole number >= 1")
    idx = np.arange(0, n_samples, every)
    if idx[-1] != n_samples - 1:
        idx = np.append(idx, n_samples - 1)
    return idx


class _Frames:
    """The figure and artists of an animation; :meth:`draw` sets them to one sample."""

    def __init__(self, view: RunView, trail: float, collision_radius: float | None, size=None,
                 dpi=80):
        from matplotlib import colormaps
        from matplotlib.collections import LineCollection
        from matplotlib.colors import Normalize
        from matplotlib.figure import Figure

        from . import style
        from ..results.metrics import slot_angles

        self.v = view
        self.trail = float(trail)
        self.radius = view.radius(collision_radius)
        n = view.agents.shape[1]
        m = n - 1
        pos = view.agents[:, :, :2]
        lo = np.minimum(np.nanmin(pos, axis=(0, 1)), np.nanmin(view.target[:, :2], axis=0)) - view.l * 0.3
        hi = np.maximum(np.nanmax(pos, axis=(0, 1)), np.nanmax(view.target[:, :2], axis=0)) + view.l * 0.3
        if size is None:  # 6 in wide, as tall as the swept area needs (within 3.5 .. 7 in)
            ratio = float((hi[1] - lo[1]) / max(hi[0] - lo[0], 1e-9))
            size = (6.0, float(np.clip(4.6 * ratio + 1.5, 3.5, 7.0)) if m <= 10 else
                    float(np.clip(4.0 * ratio + 1.5, 3.5, 7.0)))
        self.fig = Figure(figsize=size, dpi=dpi, layout="constrained")
        ax = self.ax = self.fig.add_subplot()
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel(style.label("x", "m"))
        ax.set_ylabel(style.label("y", "m"))
        self.fig.suptitle(view.title, fontsize="medium")
        ax.grid(True, alpha=0.3)

        big = m > 10
        if big:
            from matplotlib.cm import ScalarMappable

            cmap = colormaps["viridis"]
            norm = Normalize(1, max(m, 2))
            fcol = cmap(norm(np.arange(1, n)))
            sm = ScalarMappable(norm=norm, cmap=cmap)
            self.fig.colorbar(sm, ax=ax, label="follower index", shrink=0.8)
        else:
            fcol = np.array([style.follower_colour(i) for i in range(m)]).reshape(m, 4)
        self.colours = np.concatenate([np.array([style.LEADER_RGBA]), fcol]) if m else np.array([style.LEADER_RGBA])
        ms = float(np.clip(400.0 / math.sqrt(n), 1.0, 40.0))
        self.sizes = np.full(n, ms)
        self.sizes[0] = max(ms * 1.5, 30.0)

        # trails: the leader and up to MAX_TRAILS followers, one LineCollection
        if self.trail > 0:
            k = min(m, MAX_TRAILS)
            foll = np.unique(np.round(np.linspace(1, m, k)).astype(int)) if k else np.zeros(0, int)
            self.trail_ids = np.concatenate(([0], foll))
            self.trails = LineCollection([], colors=self.colours[self.trail_ids], linewidths=1.0,
                                         alpha=0.6)
            ax.add_collection(self.trails)
            self.target_trail, = ax.plot([], [], color=style.TARGET_COLOUR, lw=1.0, ls="--", alpha=0.6)
        phi = np.linspace(0.0, 2 * np.pi, 181)
        self.circle = np.stack([np.cos(phi), np.sin(phi)], axis=1) * view.l
        self.ring, = ax.plot([], [], color="0.5", lw=1.0, ls=":", label=f"desired ring (l = {view.l:g} m)")
        self.slot_angles = slot_angles(view.theta0, n)
        self.slots = None
        if n <= MAX_SLOTS:
            self.slots, = ax.plot([], [], "x", color="0.3", ms=5 if n <= 20 else 3, ls="none",
                                  label="slots (18)-(19)")
        self.scat = ax.scatter(pos[0, :, 0], pos[0, :, 1], s=self.sizes, c=self.colours,
                               edgecolors="none", zorder=3)
        self.tgt, = ax.plot([], [], "s", color=style.TARGET_COLOUR, ms=7, ls="none", label="target", zorder=4)
        ax.plot([], [], "o", color=style.LEADER_RGBA, ls="none", label="leader")
        if not big and m:
            ax.plot([], [], "o", color=fcol[0], ls="none", label=f"followers 1..{m} (by colour)")
        ring_ms = float(np.clip(1.8 * math.sqrt(self.sizes[-1]), 3.0, 12.0))  # a ring round a marker
        self.close, = ax.plot([], [], "o", mfc="none", mec="red", mew=1.5 if n <= 1000 else 0.8,
                              ms=ring_ms, ls="none",
                              label=f"closer than {self.radius:g} m" if self.radius > 0 else None, zorder=5)
        self.stamp = ax.text(0.02, 0.98, "", transform=ax.transAxes, ha="left", va="top",
                             family="monospace", bbox=dict(boxstyle="round", fc="white", ec="0.7", alpha=0.85))
        self.labels = []
        if n <= 11:  # a few agents: each named beside its marker (L the leader, 1..M)
            self.labels = [ax.text(0, 0, "L" if i == 0 else str(i), fontsize="x-small", ha="left",
                                   va="bottom", color="0.2", zorder=6) for i in range(n)]
        self.fig.legend(loc="outside lower center", ncol=4, fontsize="x-small", frameon=False)
        # the artists a frame changes; drawn over a cached background (blitting)
        self.dynamic = [a for a in (getattr(self, "trails", None), getattr(self, "target_trail", None),
                                    self.ring, self.slots, self.scat, self.tgt, self.close, self.stamp,
                                    *self.labels) if a is not None]
        for a in self.dynamic:
            a.set_animated(True)
        self._background = None

    def draw(self, k: int) -> None:
        """Set every artist to recorded sample ``k``."""
        v = self.v
        p = v.agents[k, :, :2]
        c = v.target[k, :2]
        self.scat.set_offsets(p)
        self.tgt.set_data([c[0]], [c[1]])
        self.ring.set_data(c[0] + self.circle[:, 0], c[1] + self.circle[:, 1])
        if self.slots is not None:
            self.slots.set_data(c[0] + v.l * np.cos(self.slot_angles), c[1] + v.l * np.sin(self.slot_angles))
        if self.trail > 0:
            j0 = int(np.searchsorted(v.t, v.t[k] - self.trail, side="left"))
            seg = v.agents[j0:k + 1, self.trail_ids, :2].transpose(1, 0, 2)
            self.trails.set_segments(list(seg))
            self.target_trail.set_data(v.target[j0:k + 1, 0], v.target[j0:k + 1, 1])
        text = f"t = {v.t[k]:7.2f} s"
        if self.radius > 0:
            from scipy.spatial import cKDTree

            pairs = cKDTree(p).query_pairs(self.radius, output_type="ndarray")
            ids = np.unique(pairs) if len(pairs) else np.zeros(0, int)
            self.close.set_data(p[ids, 0], p[ids, 1])
            text += f"\n{len(pairs)} pairs < {self.radius:g} m"
        self.stamp.set_text(text)
        dx = 0.012 * (self.ax.get_xlim()[1] - self.ax.get_xlim()[0])
        for i, lab in enumerate(self.labels):
            lab.set_position((p[i, 0] + dx, p[i, 1] + dx))

    def rgb(self, k: int) -> np.ndarray:
        """The rendered frame of sample ``k``, (H, W, 3) uint8."""
        canvas = self.fig.canvas
        if self._background is None:  # lay out once (constrained), then keep the axes in place
            canvas.draw()
            self.fig.set_layout_engine("none")
            canvas.draw()
            self._background = canvas.copy_from_bbox(self.fig.bbox)
        canvas.restore_region(self._background)
        self.draw(k)
        for a in self.dynamic:
            self.ax.draw_artist(a)
        return np.asarray(self.fig.canvas.buffer_rgba())[:, :, :3].copy()


def _canvas(fig):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    return FigureCanvasAgg(fig)


def render_frames(view: RunView, every: int, trail: float = 3.0,
                  collision_radius: float | None = None,
                  dpi: int = 80):
    """Yield the rendered frames, (H, W, 3) uint8 arrays, one per :func:`frame_indices` entry."""
    fr = _Frames(view, trail, collision_radius, dpi=dpi)
    _canvas(fr.fig)
    for k in frame_indices(len(view.t), every):
        yield fr.rgb(int(k))


def check_options(out: Path, fps: float, every: int | None, trail: float) -> str:
    """Raise :class:`AnimationError` on bad options; return the format ("gif" or "mp4")."""
    fmt = out.suffix.lower().lstrip(".")
    if fmt not in ("gif", "mp4"):
        raise AnimationError(f"--out {out}: the file must end in .gif or .mp4")
    if not (isinstance(fps, (int, float)) and math.isfinite(fps) and fps > 0):
        raise AnimationError(f"--fps {fps}: frames per second must be a number > 0")
    if every is not None and every < 1:
        raise AnimationError(f"--every {every}: the frame step must be a whole number >= 1")
    from ..cli.bounds import count_problem

    bad = count_problem("--fps", fps) or count_problem("--every", every)
    if bad:
        raise AnimationError(bad)
    if not (math.isfinite(trail) and trail >= 0):
        raise AnimationError(f"--trail {trail}: the trail length must be >= 0 seconds")
    if fmt == "mp4" and shutil.which("ffmpeg") is None:
        raise AnimationError(f"--out {out}: an MP4 needs ffmpeg, which is not installed (not on PATH); "
                             "write a .gif instead (through Pillow, no system dependency) or install ffmpeg")
    return fmt


def write_animation(view: RunView, out: str | os.PathLike, fps: float = 20.0, every: int | None = None,
                    trail: float = 3.0, collision_radius: float | None = None,
                    dpi: int = 80) -> Path:
    """Write the animation of ``view`` to ``out`` (``.gif`` through Pillow, ``.mp4`` through ffmpeg).

    Parameters
    ----------
    view : RunView
    out : path
        Ends in ``.gif`` or ``.mp4``; written to a temporary file in the same folder and renamed.
    fps : float
        Frames per second of the file.
    every : int, optional
        Show every K-th recorded sample (default: at most about :data:`DEFAULT_FRAMES` frames).
    trail : float
        Seconds of trail behind the leader, the target and up to :data:`MAX_TRAILS` followers (0: none).
    collision_radius : float, optional
        Circle agents closer than this to another (m); 0: off; default the run's own contact
        distance, ``2 vehicle.radius`` where it measures proximity (else off).
    dpi : int
        Pixels per inch of the frames (6 in wide, as tall as the area the agents cover needs).

    Returns
    -------
    pathlib.Path
    """
    out = Path(out)
    fmt = check_options(out, fps, every, trail)
    every = default_every(len(view.t)) if every is None else int(every)
    err = frames_memory_error(len(frame_indices(len(view.t), every)), dpi, fmt)
    if err:  # before a frame is drawn
        raise AnimationError(err)
    out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_output(out, suffix=f".{fmt}") as tmp:
        if fmt == "gif":
            _write_gif(render_frames(view, every, trail, collision_radius, dpi), tmp, fps)
        else:
            _write_mp4(view, every, trail, collision_radius, dpi, tmp, fps)
    return out


#: Largest frame, inches (6 wide, at most 7 tall: :class:`_Frames`).
FRAME_INCHES = (6.0, 7.0)


def frames_bytes(n_frames: int, dpi: float, fmt: str = "gif") -> float:
    """Peak bytes of the frames of an animation (:mod:`ti_encircle.problem.memory` leaves them out).

    A GIF holds every frame twice before it is written (the RGB frames, 3 bytes a pixel, and the
    palette images Pillow keeps, 1 byte a pixel, plus a mosaic of up to 8 frames for the
    palette); an MP4 streams them to ffmpeg, one or two frames at a time. Frames are at most
    :data:`FRAME_INCHES` at ``dpi`` pixels per inch.
    """
    pixels = FRAME_INCHES[0] * FRAME_INCHES[1] * float(dpi) ** 2
    if fmt == "mp4":
        return 4 * 3 * pixels
    return (float(n_frames) * 4 + 8 * 3 * 2) * pixels


def frames_memory_error(n_frames: int, dpi: float, fmt: str) -> str | None:
    """The refusal of an animation whose frames do not fit the memory limit, or None."""
    from ..problem.memory import format_size, memory_limit

    need = frames_bytes(n_frames, dpi, fmt)
    limit, origin = memory_limit()
    if limit is None or need <= limit:
        return None
    return (f"--dpi {dpi:g}: {n_frames} frames of up to {FRAME_INCHES[0] * dpi:.0f} x "
            f"{FRAME_INCHES[1] * dpi:.0f} pixels need about {format_size(need)} held at once "
            f"(a GIF keeps every frame), but the limit is {format_size(limit)} ({origin}); use a "
            "lower --dpi, a larger --every (fewer frames), an .mp4 (streamed), or raise the limit "
            "deliberately with --max-memory SIZE")


def _write_gif(frames, path: str, fps: float) -> None:
    """Frames -> one GIF on one adaptive palette (255 colours from up to 8 evenly spaced frames,
    so colours that appear late, e.g. collision markers, keep their hue; no dithering)."""
    from PIL import Image

    rgb = list(frames)
    pick = np.unique(np.linspace(0, len(rgb) - 1, min(8, len(rgb))).round().astype(int))
    mosaic = Image.fromarray(np.concatenate([rgb[i] for i in pick], axis=0))
    palette = mosaic.quantize(colors=255, method=Image.Quantize.MEDIANCUT)
    images = [Image.fromarray(f).quantize(palette=palette, dither=Image.Dither.NONE) for f in rgb]
    images[0].save(path, format="GIF", save_all=True, append_images=images[1:],
                   duration=max(20, int(round(1000.0 / fps))), loop=0, optimize=False, disposal=1)


def _write_mp4(view, every, trail, collision_radius, dpi, path, fps) -> None:
    from matplotlib.animation import FFMpegWriter

    fr = _Frames(view, trail, collision_radius, dpi=dpi)
    _canvas(fr.fig)
    writer = FFMpegWriter(fps=fps, codec="libx264", extra_args=["-pix_fmt", "yuv420p"])
    with writer.saving(fr.fig, path, dpi):
        for k in frame_indices(len(view.t), every):
            fr.draw(int(k))
            writer.grab_frame()


class HTMLAnimation:
    """An HTML5/JS animation (matplotlib's ``to_jshtml`` player) that a notebook shows inline.

    ``html`` is the page fragment; ``animation`` the underlying ``FuncAnimation``;
    ``n_frames`` the number of frames.
    """

    def __init__(self, animation, n_frames: int):
        self.animation = animation
        self.n_frames = n_frames
        self._html = None

    @property
    def html(self) -> str:
        if self._html is None:
            self._html = self.animation.to_jshtml()
        return self._html

    def _repr_html_(self) -> str:
        return self.html

    def __repr__(self) -> str:
        return f"<HTMLAnimation: {self.n_frames} frames (shown as a player in a notebook)>"


def html_animation(res, member: int | None = None, fps: float = 10.0, every: int | None = None,
                   trail: float = 3.0, collision_radius: float | None = None,
                   frames: int = 100) -> HTMLAnimation:
    """The animation of a result (or one ensemble member) as an HTML5/JS player for notebooks.

    ``every`` defaults to at most about ``frames`` frames (the player embeds every frame as a PNG).
    Other parameters as in :func:`write_animation`.
    """
    from matplotlib.animation import FuncAnimation

    view = RunView.of(res, member)
    check_options(Path("x.gif"), fps, every, trail)
    every = default_every(len(view.t), frames) if every is None else int(every)
    idx = frame_indices(len(view.t), every)
    fr = _Frames(view, trail, collision_radius)
    _canvas(fr.fig)
    anim = FuncAnimation(fr.fig, lambda j: fr.draw(int(idx[j])), frames=len(idx),
                         interval=1000.0 / fps, blit=False)
    return HTMLAnimation(anim, len(idx))
