"""Benchmark offscreen rendering: frames per second of the fast and the full preset.

Renders ``--frames`` frames of a built-in scenario's scene (the robot along its first
``--frames`` physics steps of a rollout under a constant action) through
:func:`wf_mujoco.render.iter_frames` with ``fast=True`` (no shadows or reflections, the
videos' default) and ``fast=False`` (MuJoCo's defaults), and, as the baseline, through a
bare ``mujoco.Renderer`` with MuJoCo's default flags in the same process. Prints
frames/s of each and their ratios.

    MUJOCO_GL=egl python scripts/bench_render.py --scenario open-field --width 320 --height 240
"""

from __future__ import annotations

import argparse
import json
import time

import mujoco
import numpy as np

from wf_mujoco import scenarios
from wf_mujoco.render.video import iter_frames
from wf_mujoco.sim import TrueWorld


def recorded_qpos(world: TrueWorld, frames: int) -> np.ndarray:
    """``(frames, nq)`` qpos of the world stepped under a gentle constant control."""
    m, d = world.model, world.data
    d.ctrl[:] = 0.3 * m.actuator_ctrlrange[:, 1] * m.actuator_ctrllimited
    qpos = np.empty((frames, m.nq))
    for k in range(frames):
        mujoco.mj_step(m, d)
        qpos[k] = d.qpos
    return qpos


def fps_of(frames: int, render) -> float:
    """Frames per second of ``render()``, which renders ``frames`` frames."""
    t0 = time.perf_counter()
    render()
    return frames / (time.perf_counter() - t0)


def raw_renderer(model: mujoco.MjModel, qpos: np.ndarray, width: int, height: int) -> None:
    """The baseline: ``mujoco.Renderer`` with MuJoCo's default scene flags."""
    data = mujoco.MjData(model)
    option = mujoco.MjvOption()
    option.geomgroup[:] = 1
    with mujoco.Renderer(model, height=height, width=width) as renderer:
        for q in qpos:
            data.qpos[:] = q
            mujoco.mj_forward(model, data)
            renderer.update_scene(data, camera="track", scene_option=option)
            renderer.render()


def main(argv: list[str] | None = None) -> dict[str, float]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="open-field")
    ap.add_argument("--frames", type=int, default=200)
    ap.add_argument("--width", type=int, default=320)
    ap.add_argument("--height", type=int, default=240)
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args(argv)

    world = TrueWorld(scenarios.load(args.scenario), seed=0)
    qpos = recorded_qpos(world, args.frames)
    model, size = world.model, {"width": args.width, "height": args.height}

    def ours(fast: bool):
        return lambda: sum(1 for _ in iter_frames(model, qpos, fast=fast, **size))

    ours(True)()  # warm up: the GL context and the shaders
    result = {
        "raw_fps": fps_of(args.frames, lambda: raw_renderer(model, qpos, **size)),
        "fast_fps": fps_of(args.frames, ours(True)),
        "full_fps": fps_of(args.frames, ours(False)),
    }
    result["fast_over_full"] = result["fast_fps"] / result["full_fps"]
    result["full_over_raw"] = result["full_fps"] / result["raw_fps"]
    if args.json:
        print(json.dumps(result))
    else:
        print(f"{args.scenario}, {args.width}×{args.height}, {args.frames} frames:")
        print(f"  bare mujoco.Renderer (defaults): {result['raw_fps']:8.1f} frames/s")
        print(f"  iter_frames, full preset:        {result['full_fps']:8.1f} frames/s")
        print(f"  iter_frames, fast preset:        {result['fast_fps']:8.1f} frames/s")
        print(
            f"  fast ÷ full {result['fast_over_full']:.1f}×, "
            f"full ÷ bare renderer {result['full_over_raw']:.2f}×"
        )
    return result


if __name__ == "__main__":
    main()
