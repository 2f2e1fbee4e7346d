"""Benchmarks: every figure beside the floor it is judged against, measured in one run.

    python -m lfmujoco.bench            # physics, the current run, 100 seeds, teams, envs
    python -m lfmujoco.bench --full     # also the video run, the sweep engines and memory
    python -m lfmujoco.bench --quick    # fewer repeats and seeds, for a smoke test
    python -m lfmujoco.bench --waves    # only the cost of the waves (64 components) beside none

Floors (what a figure cannot beat):

- **physics floor**: the same MuJoCo scene, with the same thrusts, stepped by
  ``mujoco.batch`` with the hydrodynamics off and nothing else running. Gravity is off
  too: weight and buoyancy balance in the water, but without the hydrodynamics the
  weight alone would sink the team onto the seabed, and the contacts would make that
  "floor" slower than the real run;
- **100-run floor**: 100 copies of that scene stepped together on ``--jobs`` threads;
- **without waves**: the cost of the waves (issue 33), in one process with interleaved
  repeats: the same physics with and without a wave block of 64 components
  (:func:`wave_cost`), and whole runs of `waves` against `waves` without ``[sea.waves]``
  (:func:`wave_run_cost`);
- **render floor**: the video's frames rendered and encoded from replayed states, with
  no physics or control, by the serial renderer (:func:`benchmark_render`);
  the same with 2, ``--jobs`` and twice ``--jobs`` render workers shows how it scales.

Each figure is the median of ``--repeats`` timings. These machines are shared and
noisy: compare the ratios, which are measured side by side, more than the absolute
numbers. ``--json FILE`` saves every figure.
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from lfmujoco import sweep, validation
from lfmujoco._mujoco import mujoco
from lfmujoco.hydro import Hydrodynamics
from lfmujoco.loop import run_seeds, simulate
from lfmujoco.render import VideoRecorder, select_gl
from lfmujoco.scenario import load_scenario, parse_scenario
from lfmujoco.scene import WAVE_MAGIC, scene_for, wave_userdata_offset
from lfmujoco.sim import SerialBatch, Simulation

#: The targets of issues "Native-speed physics and batched runs" and "Speed where people wait",
#: printed beside the ratios.
TARGETS = {
    "hydro / floor": ">= 0.7",
    "current / floor": "<= 4x",
    "100 seeds / floor": "<= 1.3x",
    "vector env, 16 copies": ">= 10,000 agent steps/s",
    "video / render floor": "<= 0.6x (parallel run vs serial floor)",
    "memory 10000 s / 200 s": "<= 2x",
    "acoustic / current thrust rate": "<= 0.25x (the follower's, horizontal mean)",
    "waves / none": "<= 1.2x (64 components)",
}


def _median_time(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def _scenario(name="current", **overrides):
    return load_scenario(name, overrides)


# -- physics ------------------------------------------------------------------------------------
def physics_time(sc, *, hydro: str, steps: int, runs: int = 1, nthread: int = 1, repeats: int = 3,
                 chunk: int | None = None) -> float:
    """Median wall time of ``steps`` physics steps of ``runs`` copies of ``sc``'s scene.

    ``hydro``: ``"off"`` (the floor), ``"c"`` or ``"python"`` (the NumPy callback, run by
    run). ``chunk``: steps per call, as the loop calls (default all in one call).
    """
    scene = scene_for(sc)
    model = scene.model
    if hydro == "off":
        model = copy.copy(model)
        model.opt.gravity[:] = 0.0
    batch = (SerialBatch(model, runs) if hydro == "python" else
             mujoco.batch.Batch(model, runs, nthread, persistent=True))
    batch.expand("opt.wind")[:] = np.asarray(sc.current, dtype=float)
    ctrl = batch.bind("ctrl")
    qpos, qvel = batch.bind("qpos"), batch.bind("qvel")
    q0 = model.qpos0.copy()
    chunk = chunk or steps

    def go():
        qpos[:] = q0
        qvel[:] = 0.0
        ctrl[:] = np.tile([20.0, 5.0, 1.0, 50.0, 50.0], len(scene.hulls))
        done = 0
        while done < steps:
            n = min(chunk, steps - done)
            batch.step(None, nstep=n)
            done += n

    if hydro == "off":
        return _median_time(go, repeats)
    with Hydrodynamics(python=(hydro == "python")):
        return _median_time(go, repeats)


def run_time(sc, *, repeats: int, seeds: int = 1, nthread: int = 1) -> float:
    """Median wall time of the whole loop (control, estimation, allocation, physics, metrics), no log."""
    if seeds == 1:
        return _median_time(lambda: simulate(sc, progress=False, log=None), repeats)
    return _median_time(lambda: run_seeds(sc, range(seeds), progress=False, log=None, nthread=nthread), repeats)


# -- waves ----------------------------------------------------------------------------------------
def bench_sea(components: int = 64, seed: int = 0):
    """The sea of the cost figures: the built-in ``waves`` scenario's ``[sea.waves]`` (JONSWAP,
    Hs 2 m, Tp 8 s, 20 m below the surface in 40 m of water) with ``components`` components,
    drawn as a run of seed ``seed`` draws it (:func:`lfmujoco.sea.wave_field`). Returns the
    section and its :class:`lfmujoco.waves.WaveField`. The cost does not depend on the values:
    every component is evaluated at every body and every step."""
    from lfmujoco.sea import wave_field

    spec = load_scenario("waves", {"sea.waves.components": components}).sea.waves
    return spec, wave_field(spec, np.random.SeedSequence(seed))


def without_waves(sc):
    """``sc`` with its ``[sea.waves]`` table removed (and ``[sea]`` too, were it left empty)."""
    raw = sc.model_dump(exclude_unset=True, mode="python")
    raw.get("sea", {}).pop("waves", None)
    if "sea" in raw and not raw["sea"]:
        del raw["sea"]
    return parse_scenario(raw, source=f"{sc.name} without [sea.waves]")


def wave_cost(sc, *, components: int = 64, steps: int, repeats: int) -> dict:
    """The cost of the waves' physics: ``sc``'s physics without and with a wave block of
    ``components`` (the sea of :func:`bench_sea`), side by side in this process, interleaved
    repeats; medians, s.

    ``physics``: ``steps`` steps in one ``mujoco.batch`` call with the C hydrodynamics (the waves'
    whole cost is there); ``periods``: the same steps through :class:`Simulation`, one call per
    control period as the loop calls (the rope records included). The hulls fly at world z ~ 0,
    the sea's ``mission_depth_m`` below the still surface."""
    spec, field = bench_sea(components)
    table, water_depth, mission_depth = field.table(), field.water_depth, field.surface_z
    scenes = {"none": scene_for(sc), "waves": scene_for(sc, wave_components=components)}
    ctrl0 = np.tile([20.0, 5.0, 1.0, 50.0, 50.0], len(scenes["none"].hulls))
    batches = {}
    for key, scene in scenes.items():
        batch = mujoco.batch.Batch(scene.model, 1, 1, persistent=True)
        batch.expand("opt.wind")[:] = np.asarray(sc.current, dtype=float)
        batches[key] = batch
    off = wave_userdata_offset(scenes["waves"].model.nbody)

    def physics(key):
        batch = batches[key]
        batch.bind("qpos")[:] = scenes[key].model.qpos0
        batch.bind("qvel")[:] = 0.0
        batch.bind("time")[:] = 0.0
        batch.bind("ctrl")[:] = ctrl0
        if key == "waves":
            ud = batch.bind("userdata")
            ud[:, off: off + 4] = [WAVE_MAGIC, components, water_depth, mission_depth]
            ud[:, off + 4:] = table.ravel()
        batch.step(None, nstep=steps)

    sims = {key: Simulation(scene, current=np.asarray(sc.current, dtype=float)) for key, scene in scenes.items()}
    skip = sc.substeps

    def periods(key):
        sim = sims[key]
        sim.reset()
        if key == "waves":
            sim.set_waves(table, water_depth, mission_depth)
        sim.set_thrust(None, np.broadcast_to(ctrl0.reshape(1, -1, 5), (1, len(sim.hulls), 5)).copy())
        for _ in range(steps // skip):
            sim.step(skip)

    times = {(what, key): [] for what in ("physics", "periods") for key in scenes}
    with Hydrodynamics(), sims["none"], sims["waves"]:
        for _ in range(repeats):  # interleaved: a drift in the machine's speed touches both alike
            for what, fn in (("physics", physics), ("periods", periods)):
                for key in scenes:
                    t0 = time.perf_counter()
                    fn(key)
                    times[(what, key)].append(time.perf_counter() - t0)
    out = {"components": components, "steps": steps, "repeats": repeats,
           "sea": {"hs_m": spec.hs_m, "tp_s": spec.tp_s, "mission_depth_m": mission_depth, "water_depth_m": water_depth},
           # the waves were on: how far apart the two physics' and the two Simulations' states ended, m
           "moved_m": {"physics": float(np.abs(batches["waves"].bind("qpos") - batches["none"].bind("qpos")).max()),
                       "periods": float(np.abs(sims["waves"].qpos("payload") - sims["none"].qpos("payload")).max())}}
    for what in ("physics", "periods"):
        none, waves = (statistics.median(times[(what, k)]) for k in scenes)
        out[what] = {"none_s": none, "waves_s": waves, "ratio": waves / none}
    return out


def wave_run_cost(*, repeats: int, duration: float | None = None, scenario: str = "waves") -> dict:
    """The cost of the waves in whole runs: the ``waves`` scenario (its first variant, head
    seas, 64 components) against the same scenario with ``[sea.waves]`` removed, each the
    whole loop (control, estimation, allocation, physics with the C hydrodynamics, the wave
    record, metrics; no log written), interleaved repeats in this process; medians, s."""
    sc = load_scenario(scenario, {} if duration is None else {"duration": duration}).variants()[0]
    runs = {"none": without_waves(sc), "waves": sc}
    times: dict = {key: [] for key in runs}
    metrics = {}
    for _ in range(repeats):  # interleaved, as wave_cost
        for key, run in runs.items():
            t0 = time.perf_counter()
            res = simulate(run, progress=False, log=None)
            times[key].append(time.perf_counter() - t0)
            metrics[key] = res.metrics
    none, waves = (statistics.median(times[k]) for k in runs)
    return {"scenario": sc.name, "variant": sc.label, "duration_s": sc.duration,
            "components": sc.sea.waves.components, "repeats": repeats, "none_s": none, "waves_s": waves,
            "ratio": waves / none, "times_s": times,
            # the waves were on: the leader's RMSE differs, and only the waves run has sea.waves
            "leader_rmse_x_m": {k: metrics[k]["leader"]["rmse_m"]["x"] for k in runs},
            "has_sea_waves": {k: "waves" in (metrics[k].get("sea") or {}) for k in runs}}


# -- rendering ----------------------------------------------------------------------------------
def render_floors(n_frames: int, workers, *, repeats: int, resolution=(640, 480)) -> dict:
    """Median seconds to render and encode ``n_frames`` replayed frames (the render floor),
    for each number of render workers in ``workers`` (1: the serial renderer), timed in turn."""
    times = {j: [] for j in workers}
    for _ in range(repeats):  # interleaved: a drift in the machine's speed touches every figure alike
        for j in workers:
            out = benchmark_render(n_frames=n_frames, resolution=resolution, render_jobs=j, render_only=False)
            times[j].append(n_frames / out["render_encode_fps"])
    return {j: statistics.median(t) for j, t in times.items()}


def benchmark_render(n_frames: int = 100, resolution=(640, 480), render_jobs: int = 1, *,
                     render_only: bool = True, **recorder_options) -> dict:
    """Frames per second of the video path alone: rendering only, and rendering + encoding.

    The two-hull payload scene is driven forward once beforehand and its states are
    replayed, so neither figure includes physics: the render floor. Each timing runs
    from the first frame's state (with ``render_jobs`` > 1, the workers start there) to
    the last frame rendered, or to the closed file.

    Parameters
    ----------
    n_frames : int
    resolution : (int, int)
    render_jobs : int
        As :class:`VideoRecorder`.
    render_only : bool
        Also time the rendering without the encoder (``render_fps``).

    Returns
    -------
    dict
        ``backend``, ``gl_renderer``, ``resolution``, ``frames``, ``render_jobs``,
        ``render_fps`` (if ``render_only``), ``render_encode_fps`` and ``frames_written``.
    """
    n_frames = validation.integer(n_frames, "n_frames", minimum=1)
    sc = load_scenario("current")
    scene = scene_for(sc)
    sim = Simulation(scene)
    states = np.empty((n_frames, sim.model.nq))
    ctrl = np.empty((n_frames, sim.model.nu))
    with sim:
        sim.reset()
        sim.set_thrust("leader", [10.0, 5.0, 0.0, 40.0, 35.0])
        sim.set_thrust("follower", [-5.0, 5.0, 0.0, 300.0, 40.0])
        for i in range(n_frames):
            sim.step(10)  # 0.1 s between frames
            states[i], ctrl[i] = sim._qpos[0], sim._ctrl[0]
    fps = 25.0
    opts = dict(progress=False, quiet=True, scenario=sc, fps=fps, speedup=fps * 0.1) | recorder_options
    result = {"backend": select_gl(), "resolution": tuple(resolution), "frames": int(n_frames),
              "render_jobs": int(render_jobs)}

    class _Replay:
        def __init__(self):
            self.model, self.scene, self.hulls = sim.model, scene, scene.hulls
            self._d = mujoco.MjData(sim.model)

        def data(self, run=0):
            return self._d

    def replay(rec: VideoRecorder, encode: bool) -> float:
        rp = _Replay()
        t0 = time.perf_counter()
        for i in range(n_frames):
            rp._d.qpos[:], rp._d.ctrl[:] = states[i], ctrl[i]
            rp._d.time = i * 0.1
            mujoco.mj_forward(sim.model, rp._d)  # kinematics, tendons, sensors, cameras
            rec.on_step(rp, i)
        if encode:
            rec.close()
        else:
            for _ in rec.frames():
                pass
        return time.perf_counter() - t0

    with tempfile.TemporaryDirectory() as tmp:
        if render_only:
            with VideoRecorder(sim, Path(tmp) / "render.mp4", resolution=resolution, render_jobs=render_jobs,
                               **opts) as rec:
                result["render_fps"] = n_frames / replay(rec, encode=False)
                rec._states.clear()  # nothing left to encode
        with VideoRecorder(sim, Path(tmp) / "encode.mp4", resolution=resolution, render_jobs=render_jobs,
                           **opts) as rec:
            result["render_encode_fps"] = n_frames / replay(rec, encode=True)
            result["frames_written"] = rec.frames_written
            result["gl_renderer"] = rec.gl_renderer
    return result


def video_times(sc, *, repeats: int, jobs: int, resolution=(640, 480), fps=25.0, speedup=5.0) -> dict:
    """The video run (loop + recorder with ``jobs`` render workers, closed file) beside the
    serial render floor of the same frames, and how the floor scales with the workers."""
    n_frames = int(sc.duration / speedup * fps) + 1
    workers = sorted({1, 2, jobs, 2 * jobs})
    floors = render_floors(n_frames, workers, repeats=repeats, resolution=resolution)
    scene = scene_for(sc)

    def video():
        with tempfile.TemporaryDirectory() as tmp:
            rec = VideoRecorder(scene, Path(tmp) / "video.mp4", resolution=resolution, fps=fps, speedup=speedup,
                                scenario=sc, progress=False, quiet=True, render_jobs=jobs)
            simulate(sc, progress=False, log=None, on_step=rec.on_step)
            rec.close()

    return {"frames": n_frames, "render_jobs": jobs, "render_floor_s": floors[1],
            "render_floor_by_workers_s": floors, "video_run_s": _median_time(video, repeats)}


def main_job_time(jobs: int) -> tuple[float, float]:
    """The main job, ``python -m lfmujoco.run --scenario current``, in a fresh process:
    (wall seconds, CPU seconds of the process and its render workers and encoder). The CPU
    seconds over the cores bound the wall time from below on this machine."""
    import resource  # Unix only: this figure alone needs it

    with tempfile.TemporaryDirectory() as tmp:
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "lfmujoco.run", "--scenario", "current", "--quiet", "--render-jobs",
                        str(jobs), "--out", str(Path(tmp) / "out")], check=True, capture_output=True)
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


# -- memory -------------------------------------------------------------------------------------
# VmHWM, not ru_maxrss: a child's ru_maxrss starts from its parent's peak on Linux
_PEAK = """
import re, sys, tempfile
from lfmujoco.run import main
with tempfile.TemporaryDirectory() as tmp:
    rc = main(["--scenario", "current", "--duration", sys.argv[1], "--no-video", "--quiet", "--out", tmp])
with open("/proc/self/status") as fh:
    print(re.search(r"VmHWM:\\s+(\\d+) kB", fh.read()).group(1), rc)
"""


def peak_memory_mib(duration: float) -> float:
    """Peak resident memory (MiB) of a CLI run of ``current`` lasting ``duration`` s, in a fresh
    process (Linux: its ``/proc/self/status`` high-water mark)."""
    out = subprocess.run([sys.executable, "-c", _PEAK, str(duration)], capture_output=True, text=True, check=True)
    kib, rc = out.stdout.split()[-2:]
    if rc != "0":
        raise RuntimeError(f"the {duration} s run exited {rc}: {out.stderr[-500:]}")
    return int(kib) / 1024


# -- sweeps and environments ------------------------------------------------------------------------
def sweep_rates(jobs: int, *, seeds: int = 4) -> dict:
    """Runs/s of a 4-cell x ``seeds`` sweep of 60 s ``current`` runs, locally and on a Dask LocalCluster."""
    base = _scenario(duration=60.0)
    axes = sweep.expand_grid(["current_speed=0,0.1,0.2,0.3"], [])
    out = {}
    for engine in ("local", "dask"):
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            s = sweep.run_sweep(base, axes, seeds, Path(tmp), engine=engine, jobs=jobs, progress=False, chunk=seeds)
            out[engine] = s["finished"] / (time.perf_counter() - t0)
    return out


def env_rates(steps: int, num_envs: int) -> dict:
    """Agent steps/s of FollowerFormation-v0 alone and as a vector of ``num_envs`` on the batched engine."""
    from lfmujoco.envs.follower import FollowerFormationEnv, FollowerFormationVectorEnv  # gymnasium: optional

    sc = _scenario()
    env = FollowerFormationEnv(sc)
    env.reset(seed=0)
    zero = np.zeros(3)
    t0 = time.perf_counter()
    for _ in range(steps):
        _, _, term, trunc, _ = env.step(zero)
        if term or trunc:
            env.reset()
    single = steps / (time.perf_counter() - t0)
    env.close()
    vec = FollowerFormationVectorEnv(num_envs, sc)
    vec.reset(seed=0)
    zeros = np.zeros((num_envs, 3))
    n = max(1, steps // num_envs)
    t0 = time.perf_counter()
    for _ in range(n):
        vec.step(zeros)
    vector = n * num_envs / (time.perf_counter() - t0)
    vec.close()
    return {"single": single, "vector": vector, "num_envs": num_envs}


# -- the report -----------------------------------------------------------------------------------
def _row(label, value, floor, unit, target=""):
    ratio = value / floor if floor else float("nan")
    return f"| {label} | {value:.3g} {unit} | {floor:.3g} {unit} | {ratio:.2f} | {target} |"


def _parse(argv):
    p = argparse.ArgumentParser(prog="python -m lfmujoco.bench", description=__doc__.split("\n\n")[0])
    p.add_argument("--repeats", type=int, default=3, help="timings per figure; the median is shown (default 3)")
    p.add_argument("--seeds", type=int, default=100, help="runs in the batched figure (default 100)")
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="threads for batches (default cores)")
    p.add_argument("--full", action="store_true", help="also the video run, the sweep engines and memory")
    p.add_argument("--quick", action="store_true", help="one repeat, 10 seeds: a smoke test")
    p.add_argument("--video", action="store_true", help="only the video figures of --full (and the main job)")
    p.add_argument("--waves", action="store_true", help="only the cost of the waves (64 components) beside none")
    p.add_argument("--json", type=Path, help="save every figure to this JSON file")
    args = p.parse_args(argv)
    for name in ("repeats", "seeds", "jobs"):
        if getattr(args, name) < 1:
            p.error(f"--{name} must be >= 1, got {getattr(args, name)}")
    if args.quick:
        args.repeats, args.seeds = 1, 10
    return args


def main(argv=None) -> int:
    args = _parse(argv)
    R, J = args.repeats, args.jobs
    sc = _scenario()
    steps = int(round(sc.duration / sc.timestep))
    res: dict = {"machine": {"cores": os.cpu_count(), "jobs": J, "mujoco": mujoco.__version__,
                             "python": sys.version.split()[0]}, "repeats": R}
    for line in [f"lfmujoco bench: {os.cpu_count()} cores, --jobs {J}, medians of {R}; MuJoCo {mujoco.__version__}",
                 "", "| figure | measured | floor | ratio | target |", "|---|---|---|---|---|"]:
        print(line, flush=True)
    if args.video or args.waves:
        _video(sc, args, res) if args.video else _waves(sc, steps, args, res)
        if args.json:
            args.json.write_text(json.dumps(res, indent=2) + "\n")
        return 0
    floor = _physics(sc, steps, R, res)
    _runs(sc, steps, floor, args, res)
    _waves(sc, steps, args, res)
    _teams(steps, R, res)
    _link(args, res)
    _envs(args, res)
    if args.full:
        _full(sc, args, res)
    if args.json:
        args.json.write_text(json.dumps(res, indent=2) + "\n")
    return 0


def _say(line: str) -> None:
    print(line, flush=True)


def _physics(sc, steps: int, R: int, res: dict) -> float:
    """The physics floor beside the physics with each hydrodynamics; returns the floor (s)."""
    floor = physics_time(sc, hydro="off", steps=steps, repeats=R)
    hydro = physics_time(sc, hydro="c", steps=steps, repeats=R)
    chunked = physics_time(sc, hydro="c", steps=steps, repeats=R, chunk=sc.substeps)
    python = physics_time(sc, hydro="python", steps=steps // 10, repeats=R) * 10
    res["physics"] = {"steps": steps, "floor_s": floor, "hydro_c_s": hydro, "hydro_c_per_period_s": chunked,
                      "hydro_python_s": python}
    _say(_row(f"physics floor, {steps} steps ({steps / floor:,.0f} steps/s)", floor, floor, "s"))
    _say(_row(f"physics + C hydrodynamics ({steps / hydro:,.0f} steps/s)", hydro, floor, "s",
              "floor/hydro " + f"{floor / hydro:.2f} " + TARGETS["hydro / floor"]))
    _say(_row("  the same, one call per control period", chunked, floor, "s"))
    _say(_row("physics + NumPy hydrodynamics (fallback)", python, floor, "s"))
    return floor


def _runs(sc, steps: int, floor: float, args, res: dict) -> None:
    """The whole loop: one run, then ``--seeds`` runs as one batch."""
    R, J = args.repeats, args.jobs
    run = run_time(sc, repeats=R)
    res["current_s"] = run
    _say(_row("`current` 200 s, no video", run, floor, "s", TARGETS["current / floor"]))
    floor_n = physics_time(sc, hydro="off", steps=steps, runs=args.seeds, nthread=J, repeats=max(1, R // 2))
    batch = run_time(sc, repeats=max(1, R // 2), seeds=args.seeds, nthread=J)
    res["seeds"] = {"n": args.seeds, "floor_s": floor_n, "run_s": batch}
    _say(_row(f"{args.seeds} seeds of `current`, one batch", batch, floor_n, "s", TARGETS["100 seeds / floor"]))
    _say(_row(f"  per run ({args.seeds} seeds)", batch / args.seeds, floor, "s", "vs one run's floor"))


def _waves(sc, steps: int, args, res: dict) -> None:
    """The cost of 64 wave components against none, side by side: the physics alone, per
    control period, and whole runs of `waves` against `waves` without [sea.waves]."""
    n = steps // 10 if args.quick else steps // 4  # 50 s of `current` (5 s with --quick)
    w = wave_cost(sc, components=64, steps=n, repeats=max(args.repeats, 5))
    res["waves"] = w
    p, q = w["physics"], w["periods"]
    _say(_row(f"physics + C hydrodynamics + 64 wave components, {n} steps", p["waves_s"], p["none_s"], "s",
              TARGETS["waves / none"] + " (the physics alone: the strictest reading)"))
    _say(_row("  the same through Simulation, one call per control period", q["waves_s"], q["none_s"], "s",
              TARGETS["waves / none"]))
    r = wave_run_cost(repeats=3 if args.quick else max(args.repeats, 5), duration=20.0 if args.quick else None)
    res["waves"]["run"] = r
    _say(_row(f"`waves` {r['duration_s']:g} s, whole run, vs the same without [sea.waves] "
              f"(medians of {r['repeats']}, interleaved)", r["waves_s"], r["none_s"], "s", TARGETS["waves / none"]))


def _teams(steps: int, R: int, res: dict) -> None:
    """Teams of 2, 3 and 4 hulls (a vee): a quarter of the run each."""
    res["teams"] = {}
    for n in (2, 3, 4):
        tsc = _scenario("team3", **{"formation.count": n - 1})
        f = physics_time(tsc, hydro="off", steps=steps // 4, repeats=R)
        h = physics_time(tsc, hydro="c", steps=steps // 4, repeats=R)
        loop = run_time(tsc.replace(duration=tsc.duration / 4), repeats=R)
        res["teams"][n] = {"floor_steps_per_s": steps / 4 / f, "hydro_steps_per_s": steps / 4 / h,
                           "loop_steps_per_s": steps / 4 / loop}
        _say(_row(f"team of {n} (vee): 50 s loop ({steps / 4 / loop:,.0f} steps/s; physics "
                  f"{steps / 4 / h:,.0f}, {n * steps / 4 / h:,.0f} hull-steps/s)", loop, f, "s"))


def thrust_rates(seeds: int) -> dict:
    """The follower's thrust-rate RMS (horizontal mean, N/s) in `current` (the ideal link)
    and in `acoustic` (the realistic link), over the same seeds, run here and now."""
    out = {}
    for name in ("current", "acoustic"):
        runs = [_scenario(name).replace(seed=s) for s in range(seeds)]
        rates = [r.metrics["followers"][0]["thrust_rate_rms_N_per_s"]["horizontal_mean"]
                 for r in simulate(runs, progress=False, log=None)]
        out[name] = {"mean": float(np.mean(rates)), "max": float(np.max(rates))}
    return out


def _link(args, res: dict) -> None:
    """What the acoustic link and its follower design do to the thrusters (docs/communication.md)."""
    rates = thrust_rates(2 if args.quick else 5)
    res["thrust_rate_N_per_s"] = rates
    cur, ac = rates["current"]["mean"], rates["acoustic"]["mean"]
    _say(f"| follower thrust rate RMS: `acoustic` (max {rates['acoustic']['max']:,.0f}) against `current` | "
         f"{ac:,.0f} N/s | {cur:,.0f} N/s | {ac / cur:.2f} | {TARGETS['acoustic / current thrust rate']} |")


def _envs(args, res: dict) -> None:
    envs = env_rates(500 if args.quick else 2000, 16)
    res["envs"] = envs
    _say(f"| FollowerFormation-v0 agent steps/s | {envs['single']:,.0f} alone | | | |")
    _say(f"| FollowerFormationVectorEnv, {envs['num_envs']} copies | {envs['vector']:,.0f} steps/s in all | | "
         f"{envs['vector'] / envs['single']:.1f} vs alone | {TARGETS['vector env, 16 copies']} |")
    # the ceiling the physics alone sets: the same copies stepped with nothing in Python
    sc = _scenario()
    skip = int(round(sc.control_period / sc.timestep))
    periods = 50 if args.quick else 200
    t = physics_time(sc, hydro="c", steps=periods * skip, runs=envs["num_envs"], nthread=args.jobs, chunk=skip,
                     repeats=1 if args.quick else args.repeats)
    res["envs"]["physics_ceiling"] = envs["num_envs"] * periods / t
    _say(f"|   the physics alone ({envs['num_envs']} copies, C hydrodynamics, {args.jobs} threads, {skip} steps "
         f"per agent step) | {res['envs']['physics_ceiling']:,.0f} agent steps/s at most | | "
         f"{envs['vector'] / res['envs']['physics_ceiling']:.2f} of it | |")


def _full(sc, args, res: dict) -> None:
    """``--full``: the video run, the sweep engines and the memory of a long run."""
    _video(sc, args, res)
    rates = sweep_rates(args.jobs)
    res["sweep_runs_per_s"] = rates
    _say(f"| sweep, 16 runs of 60 s | local {rates['local']:.2f} runs/s | | dask {rates['dask']:.2f} runs/s "
         f"({rates['dask'] / rates['local']:.2f} of local) | |")
    m200, m10k = peak_memory_mib(200.0), peak_memory_mib(10000.0)
    res["memory_mib"] = {"200": m200, "10000": m10k}
    _say(_row("peak memory, 10000 s run (CLI, no video)", m10k, m200, "MiB", TARGETS["memory 10000 s / 200 s"]))


def _video(sc, args, res: dict) -> None:
    """The video run beside the serial render floor, the floor by workers, the main job."""
    v = video_times(sc, repeats=max(1, args.repeats // 2), jobs=args.jobs)
    res["video"] = v
    _say(_row(f"video run, {v['frames']} frames 640x480, {args.jobs} render workers", v["video_run_s"],
              v["render_floor_s"], "s", TARGETS["video / render floor"]))
    for j, t in v["render_floor_by_workers_s"].items():
        _say(_row(f"  render floor, {j} worker{'s' if j > 1 else ''}", t, v["render_floor_s"], "s",
                  "vs the serial floor"))
    res["main_job_s"], res["main_job_cpu_s"] = main_job_time(args.jobs)
    cores = os.cpu_count() or 1
    _say(f"| the main job (`lfmujoco.run --scenario current`, whole process) | {res['main_job_s']:.3g} s | "
         f"{res['main_job_cpu_s'] / cores:.3g} s (its {res['main_job_cpu_s']:.3g} CPU s over {cores} cores) | "
         f"{res['main_job_s'] * cores / res['main_job_cpu_s']:.2f} | <= 15 s |")


if __name__ == "__main__":
    raise SystemExit(main())
