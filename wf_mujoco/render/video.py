"""Offscreen MuJoCo video: render recorded states with ``mujoco.Renderer``, write mp4 or gif.

Rendering goes through the OpenGL backend named by ``MUJOCO_GL`` (``egl`` by default,
set by :mod:`wf_mujoco` unless the user chose one; MuJoCo reads it when ``mujoco`` is
first imported). Every geom group is drawn, so obstacles (group 3) and the goal marker
and planned path (group 5) of :func:`wf_mujoco.sim.scene.build_scene` show. The
``fast`` preset turns shadows and reflections off, which renders about ten times faster
on a CPU (Mesa llvmpipe).
"""

from __future__ import annotations

import importlib
import os
import platform
from collections.abc import Iterable, Iterator
from pathlib import Path

import imageio.v2 as imageio
import mujoco
import numpy as np
from tqdm import tqdm

from wf_mujoco.errors import ConfigError, InvalidStateError
from wf_mujoco.systems.base import real_param

__all__ = ["VIDEO_SUFFIXES", "iter_frames", "render_frames", "render_rollout", "write_video"]

VIDEO_SUFFIXES = (".mp4", ".gif")

States = np.ndarray | Iterable[mujoco.MjData]


def _gl_backend() -> str:
    """The OpenGL backend of ``mujoco.Renderer``, switched to ``MUJOCO_GL`` if possible.

    MuJoCo picks its backend when ``mujoco`` is first imported. A script that imports
    ``mujoco`` before ``wf_mujoco`` (import sorting puts it first) gets the GLFW default,
    which needs a display; when ``MUJOCO_GL`` names ``egl`` or ``osmesa`` by the time we
    render and MuJoCo had no choice made for it, that backend is loaded instead.
    """
    from mujoco.rendering.classic import gl_context

    chosen = getattr(gl_context, "_MUJOCO_GL", "")
    wanted = os.environ.get("MUJOCO_GL", "").lower().strip()
    if chosen == "" and wanted in ("egl", "osmesa") and platform.system() == "Linux":
        try:
            gl_context.GLContext = importlib.import_module(f"mujoco.{wanted}").GLContext
        except (ImportError, OSError, AttributeError):
            return chosen  # the attempt to render reports the failure, with _gl_hint
        gl_context._MUJOCO_GL = wanted
        return wanted
    return chosen


def _gl_hint(backend: str) -> str:
    """What to do when offscreen rendering with ``backend`` failed."""
    if backend in ("", "glfw", "glx", "enable", "enabled", "on", "true", "1"):
        return (
            f"MuJoCo uses the {backend or 'default GLFW'} backend, which needs a display; "
            "for offscreen rendering set MUJOCO_GL=egl in the environment before Python starts"
        )
    return (
        "for EGL on a headless Linux machine install libegl1 libegl-mesa0 libgl1-mesa-dri "
        "libgbm1 (or set MUJOCO_GL=osmesa with libosmesa6)"
    )


def _check_size(model: mujoco.MjModel, width: int, height: int) -> None:
    for name, value in (("width", width), ("height", height)):
        if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
            raise ConfigError(f"{name} must be a positive number of pixels; got {value!r}")
    buf_w, buf_h = model.vis.global_.offwidth, model.vis.global_.offheight
    if width > buf_w or height > buf_h:
        raise ConfigError(
            f"a {width}×{height} image exceeds the model's {buf_w}×{buf_h} offscreen buffer; "
            f'add <visual><global offwidth="{max(width, buf_w)}" '
            f'offheight="{max(height, buf_h)}"/></visual> to the MJCF (or set '
            "spec.visual.global_.offwidth/offheight before compiling)"
        )


def _open_renderer(model: mujoco.MjModel, width: int, height: int) -> mujoco.Renderer:
    backend = _gl_backend()
    headless = not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    if backend in ("", "glfw") and platform.system() == "Linux" and headless:
        # GLFW without a display aborts the process on a second try; refuse the first.
        raise ConfigError(f"offscreen rendering is not set up: {_gl_hint(backend)}")
    try:
        return mujoco.Renderer(model, height=int(height), width=int(width))
    except Exception as exc:  # the GL backends raise many kinds; all mean "no context"
        raise ConfigError(
            f"offscreen rendering with MUJOCO_GL={backend!r} failed "
            f"({type(exc).__name__}: {' '.join(str(exc).split())}); {_gl_hint(backend)}"
        ) from exc


def _camera_id(model: mujoco.MjModel, camera: str | int) -> int:
    if isinstance(camera, str):
        cam = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
        found = cam >= 0
    else:
        cam = int(camera)
        found = -1 <= cam < model.ncam
    if not found:
        known = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_CAMERA, i) for i in range(model.ncam)]
        raise ConfigError(
            f"no camera {camera!r} in the model; cameras: {', '.join(map(str, known)) or 'none'}"
            " (or -1 for the free camera)"
        )
    return cam


def _as_qpos(model: mujoco.MjModel, qpos: np.ndarray) -> np.ndarray:
    try:
        q = np.asarray(qpos, dtype=float)
    except (TypeError, ValueError):
        raise InvalidStateError(f"qpos must be a (T, {model.nq}) array; got {qpos!r:.60}") from None
    if q.ndim != 2 or q.shape[1] != model.nq:
        raise InvalidStateError(f"qpos must have shape (T, nq={model.nq}); got {q.shape}")
    if not np.isfinite(q).all():
        bad = int(np.flatnonzero(~np.isfinite(q).all(axis=1))[0])
        raise InvalidStateError(f"qpos holds NaN or inf, first in frame {bad}")
    return q


def _states(
    model: mujoco.MjModel, states: States, data: mujoco.MjData | None
) -> Iterator[mujoco.MjData]:
    """The MjData of each frame: recorded qpos rows are set and forwarded into ``data``."""
    if isinstance(states, np.ndarray):
        q = _as_qpos(model, states)
        data = mujoco.MjData(model) if data is None else data
        for row in q:
            data.qpos[:] = row
            mujoco.mj_forward(model, data)
            yield data
    else:
        for d in states:
            if not isinstance(d, mujoco.MjData):
                raise InvalidStateError(
                    f"states must be a (T, nq) qpos array or MjData items; got {type(d).__name__}"
                )
            yield d


def iter_frames(
    model: mujoco.MjModel,
    states: States,
    *,
    data: mujoco.MjData | None = None,
    camera: str | int = "track",
    width: int = 320,
    height: int = 240,
    fast: bool = True,
) -> Iterator[np.ndarray]:
    """Render one ``(height, width, 3)`` uint8 RGB frame per state, lazily.

    Args:
        model: the compiled scene.
        states: ``(T, nq)`` recorded qpos (each is set, then ``mj_forward``), or an
            iterable of MjData already forwarded (e.g. a generator that steps a rollout).
        data: the MjData that qpos rows are written into (default: a new one).
        camera: a camera name (``"track"``, ``"top"``) or id (-1: the free camera).
        width, height: image size, pixels.
        fast: turn shadows and reflections off.

    The camera and size are checked at once; the renderer opens at the first frame and
    closes when the iterator is exhausted or closed.
    """
    cam = _camera_id(model, camera)
    _check_size(model, width, height)
    if isinstance(states, np.ndarray):
        states = _as_qpos(model, states)
    return _frames(model, states, data, cam, width, height, fast)


def _frames(
    model: mujoco.MjModel,
    states: States,
    data: mujoco.MjData | None,
    cam: int,
    width: int,
    height: int,
    fast: bool,
) -> Iterator[np.ndarray]:
    option = mujoco.MjvOption()
    option.geomgroup[:] = 1
    with _open_renderer(model, width, height) as renderer:
        if fast:
            renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
            renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
        for d in _states(model, states, data):
            renderer.update_scene(d, camera=cam, scene_option=option)
            yield renderer.render()


def render_frames(
    model: mujoco.MjModel,
    states: States,
    *,
    data: mujoco.MjData | None = None,
    camera: str | int = "track",
    width: int = 320,
    height: int = 240,
    fast: bool = True,
) -> np.ndarray:
    """Rendered frames ``(T, height, width, 3)`` uint8; arguments as :func:`iter_frames`."""
    frames = list(
        iter_frames(model, states, data=data, camera=camera, width=width, height=height, fast=fast)
    )
    if not frames:
        return np.empty((0, height, width, 3), dtype=np.uint8)
    return np.stack(frames)


def _check_video_path(path: str | os.PathLike[str]) -> Path:
    """``path`` as a Path, if it can be a video file: one line naming it otherwise."""
    p = Path(path)
    if p.suffix.lower() not in VIDEO_SUFFIXES:
        raise ConfigError(
            f"unsupported video file suffix {p.suffix!r}; use one of {', '.join(VIDEO_SUFFIXES)}",
            source=str(p),
        )
    if p.is_dir():
        raise ConfigError(
            "this is a directory; give a video file name in it (e.g. rollout.mp4)", source=str(p)
        )
    if p.parent.exists() and not p.parent.is_dir():
        raise ConfigError(
            f"{str(p.parent)!r} is a file, not a directory; write the video elsewhere",
            source=str(p),
        )
    return p


def _check_frame(frame: np.ndarray, k: int, shape: tuple[int, ...] | None) -> np.ndarray:
    f = np.asarray(frame)
    if f.ndim != 3 or f.shape[2] != 3 or f.dtype != np.uint8:
        raise InvalidStateError(
            f"frame {k} must be a (H, W, 3) uint8 RGB image; got {f.shape} {f.dtype}"
        )
    if shape is not None and f.shape != shape:
        raise InvalidStateError(f"frame {k} has shape {f.shape}, the first frame {shape}")
    return f


def write_video(
    frames: Iterable[np.ndarray], path: str | os.PathLike[str], fps: float = 30.0
) -> Path:
    """Write RGB frames ``(H, W, 3)`` uint8 to ``path`` (``.mp4``: H.264; ``.gif``); returns it.

    Frames are streamed into an mp4 (odd sizes are padded by one edge pixel, as H.264
    needs even ones); a gif is assembled in memory, and its writer merges consecutive
    identical frames into one longer frame. Parent directories are created.
    """
    p = _check_video_path(path)
    fps = real_param("fps", fps, low=0.0, unit="frames per second")
    p.parent.mkdir(parents=True, exist_ok=True)
    it = iter(frames)
    first = next(it, None)
    if first is None:
        raise InvalidStateError(f"no frames to write to {p}")
    first = _check_frame(first, 0, None)
    shape = first.shape
    if p.suffix.lower() == ".gif":
        stack = [first] + [_check_frame(f, k, shape) for k, f in enumerate(it, start=1)]
        # Pillow counts in milliseconds, and GIF in hundredths of a second.
        imageio.mimwrite(p, stack, format="GIF", duration=1000.0 / fps, loop=0)
        return p
    pad = ((0, shape[0] % 2), (0, shape[1] % 2), (0, 0))
    writer = imageio.get_writer(
        p,
        format="FFMPEG",
        mode="I",
        fps=float(fps),
        codec="libx264",
        pixelformat="yuv420p",
        macro_block_size=1,
        ffmpeg_log_level="error",
    )
    with writer:
        writer.append_data(np.pad(first, pad, mode="edge"))
        for k, f in enumerate(it, start=1):
            writer.append_data(np.pad(_check_frame(f, k, shape), pad, mode="edge"))
    return p


def render_rollout(
    model: mujoco.MjModel,
    qpos: np.ndarray,
    path: str | os.PathLike[str],
    *,
    camera: str | int = "track",
    fps: float = 30.0,
    width: int = 320,
    height: int = 240,
    fast: bool = True,
    progress: bool = True,
) -> Path:
    """Render recorded ``qpos`` ``(T, nq)`` (one frame per row) into the video ``path``.

    Each row is set, ``mj_forward`` runs, the frame is rendered and streamed to the
    file; ``progress`` shows a tqdm bar. Returns the path.
    """
    p = _check_video_path(path)
    q = _as_qpos(model, qpos)
    frames = iter_frames(model, q, camera=camera, width=width, height=height, fast=fast)
    bar = tqdm(frames, total=len(q), disable=not progress, desc=p.name, unit="frame")
    try:
        return write_video(bar, p, fps)
    finally:
        bar.close()
        frames.close()
