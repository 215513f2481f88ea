"""Animations of the flow down the chutes, drawn headless from stored frames.

The frames are a run's trajectories (every grain on the chute every
``trajectory_interval_s``); they are drawn with matplotlib's Agg canvas, so no
display is needed. GIF goes through Pillow (installed with matplotlib); MP4 (H.264)
through the ffmpeg that the ``imageio-ffmpeg`` package ships, so none is needed on
the PATH (one on the PATH is used only where that package has no binary for the
platform).
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib as mpl
import numpy as np
from matplotlib import animation
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..errors import ConfigError, ResultsError
from ..geometry import Chute

FORMATS = (".gif", ".mp4")

ANIMATION_DPI = 100
"""Dots per inch of an animation: 940 x 560 pixels for four chutes (60 gave 564 x 336,
too small to read)."""

Trajectories = dict[str, dict[str, np.ndarray]]


def frame_times(traj: Trajectories) -> np.ndarray:
    """The stored frame times (s), over every chute.

    >>> frame_times({"a": {"t": np.array([0.0, 0.02, 0.02])}, "b": {"t": np.array([0.04])}})
    array([0.  , 0.02, 0.04])
    """
    ts = [np.unique(c["t"]) for c in traj.values() if len(c["t"])]
    return np.unique(np.concatenate(ts)) if ts else np.zeros(0)


def check_options(out: Path, fps: int, every: int) -> None:
    """Refuse an animation that cannot be written, before any drawing: the file's
    suffix, the frame rate, the frame stride, and MP4 without ffmpeg."""
    suffix = Path(out).suffix.lower()
    if suffix not in FORMATS:
        raise ConfigError(f"animation {out}: the file name must end in one of {FORMATS}")
    if not 1 <= fps <= 100:
        raise ConfigError(f"fps = {fps} is not allowed: a whole number from 1 to 100")
    if every < 1:
        raise ConfigError(f"every = {every} is not allowed: a whole number >= 1")
    if suffix == ".mp4" and ffmpeg_exe() is None:
        raise ConfigError(
            f"animation {out}: MP4 needs ffmpeg: the imageio-ffmpeg package has no binary "
            "for this platform and there is none on the PATH; install ffmpeg or write a "
            ".gif (Pillow, always available)"
        )


def ffmpeg_exe() -> str | None:
    """The ffmpeg to write MP4 with: imageio-ffmpeg's own binary, else one on the PATH,
    else None."""
    try:
        import imageio_ffmpeg

        return str(imageio_ffmpeg.get_ffmpeg_exe())
    except (ImportError, RuntimeError):  # no wheel binary for this platform
        return shutil.which("ffmpeg")


def animate(
    traj: Trajectories,
    chutes: Sequence[Chute],
    out: Path,
    *,
    title: str = "",
    diameter_m: float = 1e-3,
    fps: int = 20,
    dpi: int = ANIMATION_DPI,
    every: int = 1,
) -> Path:
    """Write an animation of the grains of every chute to ``out`` (.gif or .mp4): one
    frame per ``every``-th stored time, ``fps`` frames a second; returns ``out``."""
    out = Path(out)
    check_options(out, fps, every)
    times = frame_times(traj)[::every]
    if times.size == 0:
        raise ResultsError("the trajectories hold no frames to animate")
    fig = Figure(figsize=(2.2 * len(chutes) + 0.6, 5.6))
    FigureCanvasAgg(fig)
    axes, titles = _chute_axes(fig, chutes)
    # grains at true size, or at least 1.5 pixels across so that they stay visible
    px_per_m = abs(axes[0].transData.transform((1, 0))[0] - axes[0].transData.transform((0, 0))[0])
    size_pt2 = (max(diameter_m * px_per_m, 1.5) * 72.0 / dpi) ** 2
    dots = [ax.scatter([], [], s=size_pt2, color="tab:brown", linewidths=0) for ax in axes]
    heading = fig.suptitle("", fontsize=10)

    def draw(i: int) -> list[Any]:
        t = times[i]
        for chute, dot, label in zip(chutes, dots, titles, strict=True):
            c = traj.get(chute.name)
            sel = np.isclose(c["t"], t, rtol=0, atol=1e-6) if c is not None else np.zeros(0, bool)
            xy = np.column_stack([c["x"][sel], c["y"][sel]]) if c is not None else np.zeros((0, 2))
            dot.set_offsets(xy)
            label.set_text(f"{chute.name}\n{len(xy)} grains")
        heading.set_text(f"{title}: t = {t:.2f} s (red dashes: exit line)")
        return [*dots, *titles, heading]

    anim = animation.FuncAnimation(fig, draw, frames=len(times), blit=False)
    _write_movie(anim, out, fps, dpi)
    return out


def _chute_axes(fig: Figure, chutes: Sequence[Chute]) -> tuple[list[Any], list[Any]]:
    """One panel per chute with its walls, ridges and exit line, all at one scale;
    returns the panels and their titles (drawn, so that pixel sizes are known)."""
    span = max(
        max(w[:, 0].max() for w in c.walls()) - min(w[:, 0].min() for w in c.walls())
        for c in chutes
    )
    axes = list(fig.subplots(1, len(chutes), sharey=True, squeeze=False)[0])
    titles = []
    for ax, chute in zip(axes, chutes, strict=True):
        for wall in (*chute.walls(), *chute.ridges()):
            ax.plot(wall[:, 0], wall[:, 1], color="k", lw=1.0)
        ax.axhline(chute.exit_y, color="tab:red", lw=0.8, ls="--")
        ax.set_aspect("equal")
        left, right = chute.walls()
        mid = 0.5 * (
            min(left[:, 0].min(), right[:, 0].min()) + max(right[:, 0].max(), left[:, 0].max())
        )
        ax.set_xlim(mid - 0.5 * span - 0.01, mid + 0.5 * span + 0.01)
        ax.set_xlabel("x across (m)")
        titles.append(ax.set_title(chute.name, fontsize=9))
    axes[0].set_ylim(max(c.length_m for c in chutes) + 0.03, -0.03)
    axes[0].set_ylabel("y down the chute (m)")
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    fig.canvas.draw()
    return axes, titles


def _write_movie(anim: animation.FuncAnimation, out: Path, fps: int, dpi: int) -> None:
    """Save through a temporary file and a rename, so that no half-written movie stays."""
    writer: animation.AbstractMovieWriter
    ffmpeg: dict[str, Any] = {}
    if out.suffix.lower() == ".gif":
        writer = animation.PillowWriter(fps=fps)
    else:
        ffmpeg = {"animation.ffmpeg_path": ffmpeg_exe() or "ffmpeg"}
        # H.264 in yuv420p plays everywhere; it needs even sides, hence the scale
        writer = animation.FFMpegWriter(
            fps=fps,
            codec="libx264",
            extra_args=["-pix_fmt", "yuv420p", "-vf", "scale=trunc(iw/2)*2:trunc(ih/2)*2"],
        )
    out.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=out.parent, prefix=f".{out.stem}.", suffix=out.suffix)
    os.close(fd)
    try:
        with mpl.rc_context(ffmpeg):  # type: ignore[arg-type]
            anim.save(tmp, writer=writer, dpi=dpi)
        os.chmod(tmp, 0o644)
        os.replace(tmp, out)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
