"""Benchmarks: physics steps per second, with and without the hydrodynamics callback.

Run ``python -m lfmujoco.bench``. Figures are medians over repeats measured in one
run; the machines are shared and noisy, so compare ratios, not absolute numbers.
"""

from __future__ import annotations

import argparse
import statistics
import time

import mujoco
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
    args = parser.parse_args(argv)
    print(f"physics: median steps/s over {args.repeats} x {args.steps} steps (dt = 0.01 s)")
    print(f"{'scene':<24}{'no callback':>14}{'hydro callback':>16}{'ratio':>8}")
    for n, payload in ((1, False), (2, False), (2, True)):
        bare = physics_steps_per_second(n, payload, hydro=False, steps=args.steps, repeats=args.repeats)
        with_cb = physics_steps_per_second(n, payload, hydro=True, steps=args.steps, repeats=args.repeats)
        label = f"{n} hull(s){' + payload' if payload else ''}"
        print(f"{label:<24}{bare:>14.0f}{with_cb:>16.0f}{with_cb / bare:>8.2f}")


if __name__ == "__main__":
    main()
