"""Command line: run a scenario, write metrics, time series, figures and a video.

    python -m lfmujoco.run --scenario current                 # the main job
    python -m lfmujoco.run --scenario nominal --no-payload --no-video
    python -m lfmujoco.run --scenario current --seeds 20 --no-video
    python -m lfmujoco.run --scenario team3 --set formation.spacing=5.0
    python -m lfmujoco.run --list

Outputs go to ``renders/<scenario>/`` under the current folder unless ``--out`` says
otherwise; a default folder that already holds a run is never mixed into (the next
free ``renders/<scenario>-2/``, ``-3/``... is used). A run is written into a temporary
folder beside its destination and moved into place only when it is complete, with a
manifest (``lfmujoco-manifest.json``) of the files lfmujoco wrote. ``--force`` lets a
run replace an earlier one in ``--out``, or in ``renders/<scenario>/`` itself without
``--out``: once the new run has finished, the files the old manifest lists are
replaced, and nothing else is touched (a folder without a manifest is refused). A run
that diverges, fails or is interrupted leaves the earlier output as it was; what it
logged goes to ``<out>.partial/``, marked (a ``PARTIAL`` file and ``"partial": true``).

Exit codes: 0 done; 1 a run diverged; 2 bad input; 130 interrupted (Ctrl-C).
See ``docs/outputs.md`` for every file and column.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path

import numpy as np

from lfmujoco import interrupt
from lfmujoco.batching import group_by_structure
from lfmujoco.cli import (EXIT_DIVERGED, EXIT_INTERRUPTED, EXIT_USAGE, Budget, CliError, assignment,
                          estimated_seconds, human_time, non_negative_int, parse_value, positive, resolution,
                          team_hulls, team_size_problem)
from lfmujoco.controllers.trajectory import ReferencePath
from lfmujoco.geometry import TeamError, resolved_contacts, team_geometry
from lfmujoco.metrics import to_json
from lfmujoco.outputs import MANIFEST, Staging, read_manifest, write_timeseries
from lfmujoco.plan import main as plan_main
from lfmujoco.rigging import lift_plan
from lfmujoco.scenario import (Scenario, ScenarioError, builtin_scenarios, first_line, load_scenario,
                               scenario_json_schema, scenario_reference_markdown)
from lfmujoco.summaries import monte_carlo_markdown, monte_carlo_summary, report_lines, summary_markdown
from lfmujoco.validation import GLConfigError, ViewerError

# The simulation (lfmujoco.loop, lfmujoco.scene: MuJoCo and dm_control), the figures (lfmujoco.plots:
# matplotlib) and the video and viewer (lfmujoco.render, lfmujoco.viewer, lfmujoco._gl: OpenGL) are
# imported where a run needs them: loading them here would add about 1 s to --help, --list and --schema.

__all__ = ["main", "build_parser", "summary_markdown", "monte_carlo_summary", "Budget",
           # their homes are lfmujoco.cli and lfmujoco.outputs; kept importable from here
           "parse_value", "CliError", "MANIFEST"]

CAMERAS = ("tracking", "top", "side", "payload")


def _prog() -> str:
    """``lfmujoco`` when run as the console script, else ``python -m lfmujoco.run``."""
    return "lfmujoco" if Path(sys.argv[0]).name == "lfmujoco" else "python -m lfmujoco.run"


def build_parser() -> argparse.ArgumentParser:
    """The command's arguments (README.md and docs/outputs.md describe them)."""
    p = argparse.ArgumentParser(
        prog=_prog(),
        description="Run an lfmujoco scenario: leader-follower HAUVs carrying a payload.",
    )
    p.add_argument("--scenario", metavar="NAME|FILE.toml", help="built-in name (see --list) or a TOML file")
    p.add_argument("--list", action="store_true", help="list the built-in scenarios and exit")
    p.add_argument("--schema", action="store_true", help="print the JSON Schema of scenario files and exit")
    p.add_argument("--reference", action="store_true", help="print docs/scenario-reference.md and exit")
    p.add_argument("--set", type=assignment, action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario key, e.g. --set formation.spacing=5.0 (repeatable)")
    p.add_argument("--out", type=Path, help="output folder (default renders/<scenario>/)")
    p.add_argument("--force", action="store_true",
                   help="replace the lfmujoco output already in --out (default renders/<scenario>/) once the "
                        "new run has finished; only the files lfmujoco wrote there")
    p.add_argument("--no-video", action="store_true", help="skip the MP4")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--no-payload", action="store_true", help="remove the payload and cables (the paper's setting)")
    p.add_argument("--seed", type=non_negative_int, help="random seed (default: the scenario's)")
    p.add_argument("--seeds", type=positive(int), help="Monte Carlo: run N seeds from --seed on, as one batch")
    p.add_argument("--jobs", type=positive(int), help="threads stepping the physics (default: cores)")
    p.add_argument("--duration", type=positive(float), help="simulated time, s")
    p.add_argument("--variant", help="run only this variant of a multi-run scenario")
    p.add_argument("--moving-average", type=non_negative_int, metavar="N",
                   help="Section 8 remedy: N-sample moving average on the leader's estimated states")
    p.add_argument("--resolution", type=resolution, default=(640, 480), help="video WxH (default 640x480)")
    p.add_argument("--fps", type=positive(float), default=25.0, help="video frames per second (default 25)")
    p.add_argument("--speedup", type=positive(float), default=5.0, help="sim seconds per video second (default 5)")
    p.add_argument("--camera", default="tracking", choices=CAMERAS, help="camera for the video (default tracking)")
    p.add_argument("--render-jobs", type=positive(int), default=os.cpu_count() or 1,
                   help="processes rendering the video's frames (default: cores)")
    p.add_argument("--viewer", action="store_true", help="watch the run in MuJoCo's interactive viewer (a display)")
    p.add_argument("--allow-long", action="store_true",
                   help="run even when the estimated time, disk use or team size is beyond the budget guard")
    p.add_argument("--allow-overload", action="store_true",
                   help="run even when a cable's static tension is above its working load limit (the lift plan)")
    p.add_argument("--quiet", action="store_true", help="no progress bars (and no lift plan printed)")
    return p


# -- listing ---------------------------------------------------------------------------------
def _list() -> str:
    lines = []
    for name in builtin_scenarios():
        lines.append(f"{name:<15} {first_line(load_scenario(name))}")
    return "\n".join(lines)


def _overrides(args) -> dict:
    changes = dict(args.set)
    if args.no_payload:
        changes["payload.enabled"] = False
    if args.seed is not None:
        changes["seed"] = args.seed
    if args.duration is not None:
        changes["duration"] = args.duration
    if args.moving_average is not None:
        changes["estimation.moving_average"] = args.moving_average
    return changes


# -- output folders ---------------------------------------------------------------------------
def _check_writable(folder: Path) -> None:
    """The folder can be made and written, or a one-line error naming it."""
    for parent in [folder, *folder.parents]:
        if parent.exists():
            if not parent.is_dir():
                raise CliError(f"--out {folder}: {parent} is a file, not a folder")
            if not os.access(parent, os.W_OK | os.X_OK):
                raise CliError(f"--out {folder}: {parent} is not writable")
            break
    try:
        folder.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CliError(f"--out {folder}: cannot create it ({exc.strerror})") from None


def _destination(args, name: str) -> Path:
    """Where the run goes: ``--out``, else ``renders/<name>/`` (with ``--force``, replacing
    an earlier lfmujoco run there; without it, the next free ``renders/<name>-N/``)."""
    if args.out is not None or args.force:
        # --force means the same with or without --out: this folder, replaced under the same rules
        out = args.out if args.out is not None else Path.cwd() / "renders" / name
        what = f"--out {out}" if args.out is not None else f"the default folder {out}"
        _check_writable(out)
        if out.exists() and not out.is_dir():
            raise CliError(f"{what} is a file, not a folder")
        if out.exists() and any(out.iterdir()):
            if not args.force:
                raise CliError(f"{what} is not empty; pass --force to replace an earlier lfmujoco run "
                               "there, or choose another folder")
            if read_manifest(out) is None:
                raise CliError(f"{what} does not look like an lfmujoco output folder (no {MANIFEST}); "
                               "--force only replaces files lfmujoco wrote")
        return out
    renders = Path.cwd() / "renders"
    _check_writable(renders / name)
    out, i = renders / name, 2
    while out.exists() and (not out.is_dir() or any(out.iterdir())):
        out = renders / f"{name}-{i}"
        i += 1
    return out


# -- one run's files ---------------------------------------------------------------------------
def _write_run(result, folder: Path, *, figures: bool, progress: bool) -> dict:
    folder.mkdir(parents=True, exist_ok=True)
    m = result.metrics
    (folder / "metrics.json").write_text(to_json(m, indent=2) + "\n")
    if result.log is not None:
        write_timeseries(result, folder)
    if figures and result.log is not None and len(result.log):
        from lfmujoco.plots import save_figures  # matplotlib: only when figures are drawn

        if progress:
            print("lfmujoco: writing figures", file=sys.stderr)
        save_figures(result, folder)
    (folder / "summary.md").write_text(summary_markdown([m], result.scenario))
    return m


class _LiveError:
    """Running leader RMSE, least clearance and greatest tension for the video overlay."""

    def __init__(self, sc: Scenario):
        self.reference = ReferencePath([sc], sc.control_period)
        self.sum_sq = np.zeros(2)
        self.count = 0
        self.least_clearance = math.inf
        self.greatest_tension = 0.0

    def update(self, sim, k: int) -> None:
        ref, _ = self.reference.at(k + 1)
        err = sim.hull_state(sim.hulls[0]).position[0, :2] - ref[0, :2]
        self.sum_sq += err**2
        self.count += 1
        if sim.scene.payload:
            self.least_clearance = min(self.least_clearance, float(sim.payload_clearances()[0].min()))
            self.greatest_tension = max(self.greatest_tension, float(sim.cable_tensions()[0].max()))

    def text(self, k: int) -> str:
        if not self.count:
            return ""
        x, y = np.sqrt(self.sum_sq / self.count)
        line = f"leader RMSE x {x:.2f} m  y {y:.2f} m"
        if math.isfinite(self.least_clearance):
            line += f"\nleast clearance {self.least_clearance:.2f} m  greatest tension {self.greatest_tension:.0f} N"
        return line


# -- main -----------------------------------------------------------------------------------------
def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv and argv[0] == "plan":  # `lfmujoco plan ...`: the lift plan alone, without simulating
        return plan_main(argv[1:])
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.list:
        print(_list())
        return 0
    if args.schema:
        print(json.dumps(scenario_json_schema(), indent=2))
        return 0
    if args.reference:
        print(scenario_reference_markdown(), end="")
        return 0
    if not args.scenario:
        parser.error("--scenario is required (or --list)")
    try:
        with interrupt.handling_sigint():  # a Ctrl-C sets a flag, acted on where stopping is safe
            return _main(parser, args)
    except (CliError, GLConfigError) as exc:
        print(f"{parser.prog}: error: {exc}", file=sys.stderr)
        return getattr(exc, "code", EXIT_USAGE)
    except ViewerError as exc:
        print(f"{parser.prog}: error: --viewer: {exc} (drop --viewer)", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(f"{parser.prog}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


def _main(parser, args) -> int:
    base, variants = _variants(parser, args)
    single = len(variants) == 1
    video = None if (args.no_video or not single) else {
        "resolution": args.resolution, "fps": args.fps, "speedup": args.speedup, "camera": args.camera,
        "render_jobs": args.render_jobs}
    if not single and not args.no_video:
        print("lfmujoco: multi-run scenarios write no video; use --variant LABEL for one", file=sys.stderr)
    _lift_plans(args, variants)
    _preflight(args, variants, video)
    interrupt.check()  # nothing has run yet: nothing to keep
    stage = Staging(_destination(args, base.name))
    print(f"lfmujoco: scenario {base.name!r} -> {stage.dest}", file=sys.stderr)
    done = _execute(stage, base, variants, video, args)
    if done is None:  # interrupted: what finished is kept, marked partial
        return EXIT_INTERRUPTED
    return _finish(stage, *done, single)


def _variants(parser, args) -> tuple[Scenario, list[Scenario]]:
    """The scenario and the runs the arguments ask for, each validated (bad input exits 2)."""
    try:
        base = load_scenario(args.scenario, _overrides(args))
        variants = base.variants()
        if args.variant is not None:
            chosen = [v for v in variants if v.label == args.variant]
            if not chosen:
                parser.error(f"--variant {args.variant!r} is not one of {[v.label for v in variants]}")
            variants = chosen
        if args.moving_average is not None and not all(v.estimation.enabled for v in variants):
            raise ScenarioError(f"--moving-average needs a scenario with estimation; {base.name!r} has none")
        if args.seeds is not None:
            if len(variants) > 1:
                parser.error("--seeds runs one scenario many times; pick one with --variant")
            start = variants[0].seed
            variants = [variants[0].replace(seed=start + i, label=f"seed {start + i}") for i in range(args.seeds)]
        too_big = team_size_problem(variants)
        if too_big and not args.allow_long:
            raise CliError(f"{too_big}; make the team smaller or pass --allow-long")
        estimate = sum(estimated_seconds(v) for v in variants)
        if estimate > 60:  # say so before a wait a user would otherwise take for a hang
            print(f"lfmujoco: estimated {human_time(estimate)} for {len(variants)} run(s) of up to "
                  f"{max(team_hulls(v) for v in variants)} hulls", file=sys.stderr)
        for v in variants:
            team_geometry(v)
            resolved_contacts(v)
    except (ScenarioError, TeamError) as exc:
        parser.error(str(exc))
    return base, variants


def _lift_plans(args, variants: list[Scenario]) -> None:
    """The lift plan of each run with a payload (lfmujoco.rigging): a static tension above a
    cable's WLL is refused (exit 2) unless --allow-overload; the plan's lines are printed
    (stderr; not with --quiet), the first run's in full and one line for each other that differs."""
    plans = [(v, lift_plan(v)) for v in variants if v.payload.enabled]
    for v, plan in plans:
        over = [c for c in plan.cables if c.hull in plan.overloaded]
        if over and not args.allow_overload:
            run = f" (run {v.label!r})" if len(variants) > 1 and v.label else ""
            cables = "; ".join(f"cable to {c.hull!r}: static tension {c.static_N:.4g} N > WLL {c.wll_N:.4g} N "
                               f"({c.utilisation:.0%})" for c in over)
            raise CliError(f"the payload overloads its cables{run}: {cables}, WLL = MBL {plan.rope['mbl_N']:.4g} N / "
                           f"safety factor {plan.rope['safety_factor']:g}; change cables.diameter_m, cables.material "
                           f"or payload.net_buoyancy_fraction (or cables.safety_factor), or pass --allow-overload")
    if args.quiet or not plans:
        return
    first = plans[0][1]
    lines = first.lines()
    if len(plans) > 1 and plans[0][0].label:  # say which run the full plan is
        lines[0] = lines[0].replace("lift plan:", f"lift plan ({plans[0][0].label}):", 1)
    seen = {(first.prediction, round(first.snap_load_N))}
    for v, plan in plans[1:]:
        key = (plan.prediction, round(plan.snap_load_N))
        if key not in seen:
            seen.add(key)
            lines.append(f"  {v.label}: {plan.prediction}, snap load ~{plan.snap_load_N:.0f} N")
    print("\n".join(f"lfmujoco: {line}" if i == 0 else line for i, line in enumerate(lines)), file=sys.stderr)


def _preflight(args, variants: list[Scenario], video: dict | None) -> None:
    """Refuse, before anything runs, what cannot finish: over budget, no display, no OpenGL."""
    budget = Budget.of(variants, keep_logs=True)
    if budget.problem() and not args.allow_long:
        raise CliError(f"{budget.problem()}; shorten --duration, raise timestep, or pass --allow-long")
    if args.viewer:
        from lfmujoco.viewer import require_viewer  # OpenGL and MuJoCo's viewer: only with --viewer

        require_viewer()
    if video is not None:
        try:
            from lfmujoco import _gl  # OpenGL: only for a run with a video

            _gl.require_gl()
        except GLConfigError as exc:
            raise CliError(str(exc)) from None


def _execute(stage: Staging, base: Scenario, variants: list[Scenario], video: dict | None, args):
    """Run everything into the staging folder and write the summaries: (results, summary
    text), or None when interrupted (what finished is kept, marked partial)."""
    single = len(variants) == 1
    progress = not args.quiet
    try:
        if single:
            results = [_run_single(variants[0], stage.path, video, args, progress)]
        else:
            results, _ = _run_many(variants, stage.path, args, progress)
        if interrupt.requested():  # a Ctrl-C after the runs' last look at it: what finished is kept
            raise _interrupted(results)
    except KeyboardInterrupt as exc:
        _keep_interrupted(stage, base, getattr(exc, "results", None), single)
        return None
    except (ValueError, GLConfigError, OSError) as exc:  # bad settings found while building or running
        stage.discard()
        raise CliError(str(exc).splitlines()[0] if str(exc) else type(exc).__name__) from None
    except BaseException:
        stage.discard()
        raise
    try:
        return results, _write_summaries(results, base, stage.path, single)
    except BaseException:
        stage.discard()
        raise


def _interrupted(results: list) -> KeyboardInterrupt:
    """A ``KeyboardInterrupt`` carrying the runs that finished (kept, marked partial)."""
    exc = KeyboardInterrupt()
    exc.results = results
    return exc


def _keep_interrupted(stage: Staging, base: Scenario, results, single: bool) -> None:
    if results:
        folders = [stage.path] if single else [stage.path / _slug(r.scenario.label) for r in results]
        for res, folder in zip(results, folders):
            _write_run(res, folder, figures=False, progress=False)
            (folder / "timeseries.rec").unlink(missing_ok=True)  # the raw log, now in timeseries.npz/.csv
        _write_summaries(results, base, stage.path, single)
        where = stage.keep_partial()
        print(f"{_prog()}: interrupted at t = {max(r.metrics['simulated_s'] for r in results):.1f} s; what "
              f"finished is in {where} (marked partial)", file=sys.stderr)
    else:
        stage.discard()
        print(f"{_prog()}: interrupted", file=sys.stderr)


def _finish(stage: Staging, results, text: str, single: bool) -> int:
    """Move a finished output into place (a diverged one is kept aside, marked) and report."""
    diverged = [r for r in results if r.status == "diverged"]
    if diverged:
        where = stage.keep_partial()
        for r in diverged:
            d = r.metrics["diverged"]
            print(f"{_prog()}: {r.scenario.label or r.scenario.name} diverged at t = {d['at_s']:.2f} s "
                  f"({d['reason']}); what was logged is in {where}, marked incomplete", file=sys.stderr)
        if single:
            print("\n".join(report_lines(results[0].metrics)))
        return EXIT_DIVERGED
    dest = stage.commit()
    print("\n".join(report_lines(results[0].metrics)) if single else text)
    print(f"lfmujoco: wrote {dest}", file=sys.stderr)
    return 0


def _slug(label: str) -> str:
    return label.replace(" ", "-").replace("/", "-") or "run"


def _write_summaries(results, base, folder: Path, single: bool) -> str:
    metrics = [r.metrics for r in results]
    if single:
        return (folder / "summary.md").read_text() if (folder / "summary.md").exists() else ""
    (folder / "summary.json").write_text(to_json(metrics, indent=2) + "\n")
    text = summary_markdown(metrics, base)
    if all(r.scenario.label.startswith("seed ") for r in results) and len(results) > 1:
        stats = monte_carlo_summary(metrics)
        (folder / "monte_carlo.json").write_text(to_json(stats, indent=2) + "\n")
        every = text.split("\n", 1)[1].lstrip("\n")  # the table of every seed, under this page's own title
        text = monte_carlo_markdown(stats, base) + "\n## Every seed\n\n" + every
        if not any(r.status == "interrupted" for r in results):
            from lfmujoco.plots import save_seed_figures  # matplotlib: only when figures are drawn

            save_seed_figures(metrics, folder)
    (folder / "summary.md").write_text(text)
    return text


def _run_single(sc: Scenario, folder: Path, video: dict | None, args, progress: bool):
    from lfmujoco.loop import SimulationInterrupted, simulate  # the simulation stack (MuJoCo): see the top

    raw = folder / "timeseries.rec"
    recorder = viewer = None
    on_step = None
    if video is not None or args.viewer:
        from lfmujoco.scene import scene_for  # MuJoCo: see the top

        live = _LiveError(sc)
        scene = scene_for(sc)
        if video is not None:
            from lfmujoco.render import VideoRecorder  # OpenGL: only for a run with a video

            recorder = VideoRecorder(scene, folder / "video.mp4", overlay_text=live.text, progress=False,
                                     quiet=not progress, scenario=sc, **video)
        if args.viewer:
            from lfmujoco.viewer import LiveViewer  # OpenGL and MuJoCo's viewer: only with --viewer

            viewer = LiveViewer(scene, scenario=sc, overlay_text=live.text)

        def on_step(sim, k):
            live.update(sim, k)
            if recorder is not None:
                recorder.on_step(sim, k)
            if viewer is not None:
                viewer.on_step(sim, k)

    try:
        result = simulate(sc, progress=progress, on_step=on_step, log=raw, nthread=1)
    except SimulationInterrupted as exc:
        _close(recorder, viewer, interrupted=True)
        raise exc
    except BaseException:
        _close(recorder, viewer, interrupted=True)
        raise
    if recorder is not None:
        recorder.draw_link(result.records)  # the acoustic link's messages and beliefs, where the run has one
        recorder.render_in_background()  # the render workers draw the video while the figures are drawn here
    try:
        _write_run(result, folder, figures=not args.no_figures, progress=progress)
        _close(recorder, viewer, interrupted=False)  # waits for the video (which stops at a Ctrl-C)
        interrupt.check()
    except BaseException as exc:
        _close(recorder, viewer, interrupted=True)
        if isinstance(exc, KeyboardInterrupt):
            exc.results = [result]  # the run itself had finished: its files are kept, marked partial
        raise
    raw.unlink(missing_ok=True)
    return result


def _close(recorder, viewer, *, interrupted: bool) -> None:
    if recorder is not None:
        recorder.close(stop=interrupted)
        if interrupted and recorder.path.exists():
            # a truncated video is kept under a name that says so
            recorder.path.rename(recorder.path.with_name("video.partial.mp4"))
    if viewer is not None:
        viewer.close()


def _run_many(variants: list[Scenario], folder: Path, args, progress: bool):
    from tqdm import tqdm

    from lfmujoco.loop import SimulationInterrupted, simulate_batch  # the simulation stack (MuJoCo): see the top

    folders = [folder / _slug(v.label) for v in variants]
    for f in folders:
        f.mkdir(parents=True, exist_ok=True)
    jobs = args.jobs or os.cpu_count() or 1
    results: list = [None] * len(variants)
    bar = tqdm(total=len(variants), desc="runs", unit="run", disable=not progress)
    try:
        for idx in group_by_structure(variants):
            runs = [variants[i] for i in idx]
            try:
                part = simulate_batch(runs, progress=progress, log=[folders[i] / "timeseries.rec" for i in idx],
                                      nthread=min(jobs, len(runs)), label=f"{len(runs)} run(s)")
            except SimulationInterrupted as exc:
                for i, res in zip(idx, exc.results):
                    results[i] = res
                done = [r for r in results if r is not None]
                exc.results = done
                raise
            for i, res in zip(idx, part):
                results[i] = res
                _write_run(res, folders[i], figures=False, progress=False)
                (folders[i] / "timeseries.rec").unlink(missing_ok=True)
            bar.update(len(idx))
            if interrupt.requested():  # between two batches: the finished ones are kept
                raise _interrupted([r for r in results if r is not None])
    finally:
        bar.close()
    return results, folders


if __name__ == "__main__":
    raise SystemExit(main())  # main() handles SIGINT itself, whatever this process inherited
