"""Benchmarks: physics steps per second with and without the hydrodynamics callback,
offscreen rendering throughput, and (``--full``) the whole 200 s ``current`` run with
and without video.

Run ``python -m lfmujoco.bench [--full]``. Figures are medians over repeats measured
in one run; the machines are shared and noisy, so compare ratios, not absolute numbers.
"""

from __future__ import annotations

import argparse
import statistics
import time

from lfmujoco._mujoco import mujoco
import numpy as np

from lfmujoco.scene import build_scene
from lfmujoco.sim import Simulation


def physics_steps_per_second(n_hulls: int, payload: bool, *, hydro: bool, steps: int, repeats: int):
    scene = build_scene(n_hulls, payload=payload)
    sim = Simulation(scene)
    rates = []
    for _ in range(repeats):
        sim.reset()
        sim.data.ctrl[:] = np.tile([20.0, 0, 0, 50, 50], len(scene.hulls))
        if hydro:
            with sim:
                t0 = time.perf_counter()
                mujoco.mj_step(sim.model, sim.data, steps)
                dt = time.perf_counter() - t0
        else:
            t0 = time.perf_counter()
            mujoco.mj_step(sim.model, sim.data, steps)
            dt = time.perf_counter() - t0
        rates.append(steps / dt)
    return statistics.median(rates)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(prog="python -m lfmujoco.bench", description=__doc__)
    parser.add_argument("--steps", type=int, default=5000, help="physics steps per repeat")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--frames", type=int, default=100, help="frames per rendering repeat")
    parser.add_argument("--full", action="store_true", help="also time the whole current run with video")
    args = parser.parse_args(argv)
    print(f"physics: median steps/s over {args.repeats} x {args.steps} steps (dt = 0.01 s)")
    print(f"{'scene':<24}{'no callback':>14}{'hydro callback':>16}{'ratio':>8}")
    for n, payload in ((1, False), (2, False), (2, True)):
        bare = physics_steps_per_second(n, payload, hydro=False, steps=args.steps, repeats=args.repeats)
        with_cb = physics_steps_per_second(n, payload, hydro=True, steps=args.steps, repeats=args.repeats)
        label = f"{n} hull(s){' + payload' if payload else ''}"
        print(f"{label:<24}{bare:>14.0f}{with_cb:>16.0f}{with_cb / bare:>8.2f}")

    from lfmujoco.render import benchmark_render

    print(f"\nrendering: median over {args.repeats} x {args.frames} frames, tracking camera")
    for res in ((640, 480), (1280, 720)):
        runs = [benchmark_render(n_frames=args.frames, resolution=res) for _ in range(args.repeats)]
        render = statistics.median(r["render_fps"] for r in runs)
        both = statistics.median(r["render_encode_fps"] for r in runs)
        print(f"{res[0]}x{res[1]}: render {render:.1f} frames/s, render + H.264 encode {both:.1f} frames/s "
              f"({runs[0]['gl_renderer']})")

    if args.full:
        full_run(args.repeats)


def full_run(repeats: int) -> None:
    """Wall time of the main job: 200 s of `current`, with and without the 640x480 video."""
    import tempfile
    from pathlib import Path

    from lfmujoco.run import run_one
    from lfmujoco.scenario import load_scenario

    sc = load_scenario("current")
    video = {"resolution": (640, 480), "fps": 25.0, "speedup": 5.0, "camera": "tracking"}
    times = {"no video": [], "video 640x480": []}
    for _ in range(max(1, repeats // 2)):
        for label, vid in (("no video", None), ("video 640x480", video)):
            with tempfile.TemporaryDirectory() as tmp:
                t0 = time.perf_counter()
                run_one(sc, Path(tmp), video=vid, figures=True, progress=False)
                times[label].append(time.perf_counter() - t0)
    print("\nfull `current` run (200 s simulated, figures included): median wall time")
    for label, values in times.items():
        print(f"{label:<16}{statistics.median(values):>8.1f} s  ({len(values)} runs)")


if __name__ == "__main__":
    main()
