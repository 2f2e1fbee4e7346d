"""Command line: run a scenario, write metrics, time series, figures and a video.

    python -m lfmujoco.run --scenario current                 # the main job
    python -m lfmujoco.run --scenario nominal --no-payload --no-video
    python -m lfmujoco.run --scenario current --seeds 20 --no-video
    python -m lfmujoco.run --list

Outputs go to ``renders/<scenario>/`` unless ``--out`` says otherwise. A default
folder that already holds a run is never mixed into: the next free
``renders/<scenario>-2/``, ``-3/``... is used. An explicit ``--out`` that is not
empty needs ``--force``, which clears it first. See ``docs/outputs.md`` for every
file and column.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import shutil
import sys
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np

from lfmujoco import paper
from lfmujoco.scenario import Scenario, ScenarioError, builtin_scenarios, first_line, load_scenario

__all__ = ["main", "build_parser"]



def _resolution(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--resolution must look like 640x480, got {text!r}") from None
    if w <= 0 or h <= 0 or w % 2 or h % 2:
        raise argparse.ArgumentTypeError(f"--resolution needs even, positive width and height, got {text!r}")
    return w, h


def _positive(kind):
    def parse(text):
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a {kind.__name__}, got {text!r}") from None
        if not (v > 0 and math.isfinite(v)):
            raise argparse.ArgumentTypeError(f"must be > 0, got {text!r}")
        return v

    return parse


def _non_negative_int(text):
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text!r}")
    return v


def _prog() -> str:
    """``lfmujoco`` when run as the console script, else ``python -m lfmujoco.run``."""
    return "lfmujoco" if Path(sys.argv[0]).name == "lfmujoco" else "python -m lfmujoco.run"


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=_prog(),
        description="Run an lfmujoco scenario: leader-follower HAUVs carrying a payload.",
    )
    p.add_argument("--scenario", metavar="NAME|FILE.toml", help="built-in name (see --list) or a TOML file")
    p.add_argument("--list", action="store_true", help="list the built-in scenarios and exit")
    p.add_argument("--out", type=Path, help="output folder (default renders/<scenario>/)")
    p.add_argument("--force", action="store_true", help="clear a non-empty --out folder first")
    p.add_argument("--no-video", action="store_true", help="skip the MP4")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--no-payload", action="store_true", help="remove the payload and cables (the paper's setting)")
    p.add_argument("--seed", type=_non_negative_int, help="random seed (default: the scenario's)")
    p.add_argument("--seeds", type=_positive(int), help="Monte Carlo: run N seeds from --seed on, in parallel")
    p.add_argument("--jobs", type=_positive(int), help="worker processes for multi-run (default: cores)")
    p.add_argument("--duration", type=_positive(float), help="simulated time, s")
    p.add_argument("--variant", help="run only this variant of a multi-run scenario")
    p.add_argument("--moving-average", type=_non_negative_int, metavar="N",
                   help="Section 8 remedy: N-sample moving average on the leader's estimated states")
    p.add_argument("--resolution", type=_resolution, default=(640, 480), help="video WxH (default 640x480)")
    p.add_argument("--fps", type=_positive(float), default=25.0, help="video frames per second (default 25)")
    p.add_argument("--speedup", type=_positive(float), default=5.0, help="sim seconds per video second (default 5)")
    p.add_argument("--camera", default="tracking", choices=("tracking", "top"),
                   help="camera for the video (default tracking)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    return p


def _list() -> str:
    lines = []
    for name in builtin_scenarios():
        lines.append(f"{name:<15} {first_line(load_scenario(name))}")
    return "\n".join(lines)


def _configure(sc: Scenario, args) -> Scenario:
    changes = {}
    if args.no_payload:
        changes["payload.enabled"] = False
    if args.seed is not None:
        changes["seed"] = args.seed
    if args.duration is not None:
        changes["duration"] = args.duration
    if args.moving_average is not None:
        if not sc.estimation.enabled:
            raise ScenarioError(f"--moving-average needs a scenario with estimation; {sc.name!r} has none")
        changes["estimation.moving_average"] = args.moving_average
    return sc.replace(**changes) if changes else sc


def _clear(out: Path) -> None:
    """Remove an earlier run's folder, and nothing that does not look like one."""
    if not any((out / f).exists() for f in ("metrics.json", "summary.json")):
        raise SystemExit(f"error: refusing to clear {out}: it does not look like an lfmujoco output folder")
    shutil.rmtree(out)


def _output_dir(args, name: str) -> Path:
    if args.out is not None:
        out = args.out
        if out.exists() and not out.is_dir():
            raise SystemExit(f"error: --out {out} is a file, not a folder")
        if out.exists() and any(out.iterdir()):
            if not args.force:
                raise SystemExit(
                    f"error: --out {out} is not empty; pass --force to clear it, or choose another folder"
                )
            _clear(out)
        out.mkdir(parents=True, exist_ok=True)
        return out
    renders = Path.cwd() / "renders"
    out = renders / name
    i = 2
    while out.exists() and (not out.is_dir() or any(out.iterdir())):
        if args.force and out.is_dir():
            _clear(out)
            break
        out = renders / f"{name}-{i}"
        i += 1
    out.mkdir(parents=True, exist_ok=True)
    return out


# -- one run ------------------------------------------------------------------------
def run_one(sc: Scenario, out: Path | None, *, video: dict | None, figures: bool, progress: bool) -> dict:
    """Simulate one scenario; write its files to ``out`` (if given); return metrics."""
    from lfmujoco.loop import simulate
    from lfmujoco.metrics import compute_metrics
    from lfmujoco.outputs import write_timeseries

    recorder = None
    on_step = None
    if video is not None:
        from lfmujoco.loop import build_for
        from lfmujoco.render import VideoRecorder

        live = _LiveError(sc)
        recorder = VideoRecorder(
            build_for(sc), out / "video.mp4", reference=live.path, overlay_text=live.text,
            progress=False, quiet=not progress, **video,  # the simulation's bar covers both
        )

        def on_step(sim, k):
            live.update(sim, k)
            recorder.on_step(sim, k)

    try:
        result = simulate(sc, progress=progress, on_step=on_step)
    finally:
        if recorder is not None:
            recorder.close()
    metrics = compute_metrics(result)
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        (out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
        write_timeseries(result, out)
        if figures:
            from lfmujoco.plots import save_figures

            if progress:
                print("lfmujoco: writing figures", file=sys.stderr)
            save_figures(result, out)
        (out / "summary.md").write_text(summary_markdown([metrics], sc))
    return metrics


class _LiveError:
    """Running leader RMSE for the video overlay, from the simulation as it runs."""

    def __init__(self, sc: Scenario):
        from lfmujoco.controllers.trajectory import WaypointTrajectory

        self.dt = sc.control_period
        tr = sc.trajectory
        if tr.goal is None:
            traj = WaypointTrajectory(np.array(tr.waypoints), np.array(tr.segment_times),
                                      continuity=tr.continuity)
            self.reference = lambda t: traj.evaluate(t)[0]
            times = np.arange(0.0, sc.duration + self.dt, self.dt)
            self.path = np.array([self.reference(t) for t in times])
        else:
            self.reference = lambda t: np.array(tr.goal)
            self.path = np.array([tr.goal, tr.goal])
        self.sum_sq = np.zeros(2)
        self.count = 0

    def update(self, sim, k: int) -> None:
        err = sim.hull_state(sim.scene.leader).position[:2] - self.reference(sim.time)[:2]
        self.sum_sq += err**2
        self.count += 1

    def text(self, k: int) -> str:
        if not self.count:
            return ""
        x, y = np.sqrt(self.sum_sq / self.count)
        return f"leader RMSE x {x:.2f} m  y {y:.2f} m"


def _worker(payload):
    sc, out, progress = payload
    return run_one(sc, out, video=None, figures=False, progress=progress)


def run_many(runs: list[tuple[str, Scenario, Path]], *, jobs: int, progress: bool) -> list[dict]:
    """Run several scenarios in worker processes; results in the given order."""
    from tqdm import tqdm

    results: list[dict | None] = [None] * len(runs)
    jobs = max(1, min(jobs, len(runs)))
    bar = tqdm(total=len(runs), desc="runs", unit="run", disable=not progress)
    if jobs == 1:
        for i, (_, sc, out) in enumerate(runs):
            results[i] = _worker((sc, out, False))
            bar.update(1)
    else:
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            futures = {pool.submit(_worker, (sc, out, False)): i for i, (_, sc, out) in enumerate(runs)}
            for fut in as_completed(futures):
                results[futures[fut]] = fut.result()
                bar.update(1)
    bar.close()
    for (label, _, _), m in zip(runs, results):
        m["variant"] = label
    return results


# -- summaries ------------------------------------------------------------------------
def _f(v, digits=2):
    return "n/a" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.{digits}f}"


def _yes(v) -> str:
    return "n/a" if v is None else "yes" if v else "NO"


def summary_markdown(metrics: list[dict], sc: Scenario) -> str:
    """A human-readable table of every run, next to the paper's numbers."""
    lines = [f"# {sc.name}", "", first_line(sc), ""]
    ref = paper.PAPER.get(sc.name)
    lines += [
        "| run | leader RMSE x, y (m) | follower RMSE x, y (m) | follower vel. RMSE u, v (m/s) "
        "| peak thruster force after settling, leader / follower (N) | requests within limit "
        "| req. 1 | req. 2 | req. 3 | payload stable |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for m in metrics:
        f = m["followers"][0] if m["followers"] else None
        lead_peak = max(m["leader"]["peak_thrust_after_settle_N"])  # nan before settling
        fol_peak = max((max(x["peak_thrust_after_settle_N"]) for x in m["followers"]), default=None)
        r = m["requirements"]
        p = m.get("payload")
        label = m.get("variant") or f"seed {m['seed']}"
        lines.append(
            f"| {label} | {_f(m['leader']['rmse_m']['x'])}, {_f(m['leader']['rmse_m']['y'])} "
            f"| {_f(f and f['rmse_m']['x'])}, {_f(f and f['rmse_m']['y'])} "
            f"| {_f(f and f['velocity_rmse_mps']['u'])}, {_f(f and f['velocity_rmse_mps']['v'])} "
            f"| {_f(lead_peak, 0)} / {_f(fol_peak, 0)} | {_yes(m['thrust_requests_within_limit_after_settle'])} "
            f"| {_yes(r['follower_rmse_le_3m'])} "
            f"| {_yes(r['leader_rmse_le_5m'])} | {_yes(r['thrust_le_300N'])} "
            f"| {'n/a' if p is None else ('yes' if p['stable'] else 'NO: ' + ', '.join(p['reasons']))} |"
        )
    if ref is not None:
        lines += ["", "The paper's numbers:", ""]
        if sc.name == "methods":
            lines += ["| method | follower RMSE x, y (m) |", "|---|---|"]
            lines += [f"| {k} | {v['x']:.2f}, {v['y']:.2f} |" for k, v in ref.items()]
        else:
            lines += ["| quantity | x | y |", "|---|---|---|"]
            for key, vals in ref.items():
                a, b = list(vals.values())
                lines.append(f"| {key} | {a:.2f} | {b:.2f} |")
    lines += ["", "Requirements (paper Sec. 4): 1 follower RMSE <= 3 m, 2 leader RMSE <= 5 m, "
              "3 applied thruster forces within the 300 N operating range, which the paper meets by "
              "saturating there. Peak forces are quoted after the scenario's settle time "
              f"({sc.settle_time:g} s): the follower's initial dash to its station saturates its "
              "thrusters by design. 'Requests within limit' says whether the controllers asked for "
              "no more than the limit after that time.", ""]
    return "\n".join(lines)


def monte_carlo_summary(metrics: list[dict]) -> dict:
    """Mean, std and worst of every RMSE, and the fraction of seeds meeting each requirement."""
    def collect(path):
        vals = []
        for m in metrics:
            node = m
            for key in path:
                node = node[key]
            vals.append(node)
        a = np.array(vals, dtype=float)
        return {"mean": float(a.mean()), "std": float(a.std(ddof=1)) if len(a) > 1 else 0.0,
                "worst": float(a.max()), "best": float(a.min())}

    stats = {
        "leader_rmse_m": {ax: collect(("leader", "rmse_m", ax)) for ax in ("x", "y")},
        "followers": [],
    }
    for i, f in enumerate(metrics[0]["followers"]):
        stats["followers"].append({
            "name": f["name"],
            "rmse_m": {ax: collect(("followers", i, "rmse_m", ax)) for ax in ("x", "y")},
            "velocity_rmse_mps": {ax: collect(("followers", i, "velocity_rmse_mps", ax)) for ax in ("u", "v")},
        })
    if "measurement_rmse_m" in metrics[0]["leader"].get("estimate", {}):
        stats["leader_estimate_rmse_m"] = {
            ax: collect(("leader", "estimate", "position_rmse_m", ax)) for ax in ("x", "y")
        }
        stats["leader_measurement_rmse_m"] = {
            ax: collect(("leader", "estimate", "measurement_rmse_m", ax)) for ax in ("x", "y")
        }
    stats["leader_heading_error_rms_deg"] = collect(("leader", "heading_error_rms_deg"))
    keys = metrics[0]["requirements"]
    stats["requirements_met_fraction"] = {
        k: None if metrics[0]["requirements"][k] is None
        else float(np.mean([bool(m["requirements"][k]) for m in metrics])) for k in keys
    }
    stats["all_requirements_met_fraction"] = float(
        np.mean([all(v is not False for v in m["requirements"].values()) for m in metrics])
    )
    if "payload" in metrics[0]:
        stats["payload_stable_fraction"] = float(np.mean([m["payload"]["stable"] for m in metrics]))
    stats["seeds"] = [m["seed"] for m in metrics]
    return stats


def monte_carlo_markdown(stats: dict, sc: Scenario) -> str:
    n = len(stats["seeds"])
    lines = [f"# {sc.name}: Monte Carlo over {n} seeds ({stats['seeds'][0]}..{stats['seeds'][-1]})", "",
             "| quantity | mean ± std | worst | paper |", "|---|---|---|---|"]
    ref = paper.PAPER.get(sc.name, {})

    def row(label, s, p=None):
        lines.append(f"| {label} | {s['mean']:.2f} ± {s['std']:.2f} | {s['worst']:.2f} | {'' if p is None else f'{p:.2f}'} |")

    for ax in ("x", "y"):
        row(f"leader RMSE {ax} (m)", stats["leader_rmse_m"][ax], ref.get("leader_rmse_m", {}).get(ax))
    for f in stats["followers"]:
        for ax in ("x", "y"):
            row(f"{f['name']} RMSE {ax} (m)", f["rmse_m"][ax], ref.get("follower_rmse_m", {}).get(ax))
    if "leader_estimate_rmse_m" in stats:
        for ax in ("x", "y"):
            row(f"leader KF estimate error {ax} (m)", stats["leader_estimate_rmse_m"][ax])
            row(f"leader raw measurement error {ax} (m)", stats["leader_measurement_rmse_m"][ax])
    row("leader heading error RMS (deg)", stats["leader_heading_error_rms_deg"])
    lines += ["", "| requirement | fraction of seeds met |", "|---|---|"]
    for k, v in stats["requirements_met_fraction"].items():
        lines.append(f"| {k} | {'n/a' if v is None else f'{v:.0%}'} |")
    lines.append(f"| all three | {stats['all_requirements_met_fraction']:.0%} |")
    if "payload_stable_fraction" in stats:
        lines.append(f"| payload stable | {stats['payload_stable_fraction']:.0%} |")
    return "\n".join(lines) + "\n"


# -- main ---------------------------------------------------------------------------
def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.list:
        print(_list())
        return 0
    if not args.scenario:
        parser.error("--scenario is required (or --list)")
    try:
        base = load_scenario(args.scenario)
        variants = base.variants()
        if args.variant is not None:
            chosen = [v for v in variants if v.label == args.variant]
            if not chosen:
                parser.error(f"--variant {args.variant!r} is not one of {[v.label for v in variants]}")
            variants = chosen
        # Command-line overrides go last, so that they win over a variant's own keys.
        variants = [_configure(v, args) for v in variants]
    except ScenarioError as exc:
        parser.error(str(exc))
    if args.seeds is not None:
        if len(variants) > 1:
            parser.error("--seeds runs one scenario many times; pick one with --variant")
        start = variants[0].seed
        variants = [dataclasses.replace(variants[0].replace(seed=start + i), label=f"seed {start + i}")
                    for i in range(args.seeds)]
    progress = not args.quiet

    out = _output_dir(args, base.name)
    print(f"lfmujoco: scenario {base.name!r} -> {out}", file=sys.stderr)
    try:
        if len(variants) == 1:
            video = None if args.no_video else {
                "resolution": args.resolution, "fps": args.fps, "speedup": args.speedup, "camera": args.camera,
            }
            _report(run_one(variants[0], out, video=video, figures=not args.no_figures, progress=progress))
            return 0
        runs = [(v.label, v, out / v.label.replace(" ", "-").replace("/", "-")) for v in variants]
        if not args.no_video:
            print("lfmujoco: multi-run scenarios write no video; use --variant LABEL for one", file=sys.stderr)
        metrics = run_many(runs, jobs=args.jobs or os.cpu_count() or 1, progress=progress)
    except ValueError as exc:  # bad settings found while building or running, e.g. a lost observability
        print(f"{parser.prog}: error: {exc}", file=sys.stderr)
        return 2
    (out / "summary.json").write_text(json.dumps(metrics, indent=2) + "\n")
    text = summary_markdown(metrics, base)
    if args.seeds is not None:
        stats = monte_carlo_summary(metrics)
        (out / "monte_carlo.json").write_text(json.dumps(stats, indent=2) + "\n")
        text = monte_carlo_markdown(stats, base) + "\n## Every seed\n\n" + text
    (out / "summary.md").write_text(text)
    print(text)
    return 0


def _report(m: dict) -> None:
    l, r = m["leader"], m["requirements"]
    print(f"leader RMSE x {l['rmse_m']['x']:.2f} m, y {l['rmse_m']['y']:.2f} m")
    for f in m["followers"]:
        print(f"{f['name']} RMSE x {f['rmse_m']['x']:.2f} m, y {f['rmse_m']['y']:.2f} m; "
              f"velocity RMSE u {f['velocity_rmse_mps']['u']:.2f}, v {f['velocity_rmse_mps']['v']:.2f} m/s")
    if "estimate" in l and "measurement_rmse_m" in l["estimate"]:
        e = l["estimate"]
        print(f"leader KF position error x {e['position_rmse_m']['x']:.2f} m vs raw measurement "
              f"{e['measurement_rmse_m']['x']:.2f} m")
    if "payload" in m:
        p = m["payload"]
        print(f"payload {'stable' if p['stable'] else 'NOT stable: ' + ', '.join(p['reasons'])}; "
              f"max tilt {p['max_tilt_deg']:.1f} deg, max tension {p['max_tension_N']:.0f} N")
    print("requirements: " + ", ".join(
        f"{k} {'n/a' if v is None else 'met' if v else 'NOT met'}" for k, v in r.items()))
    print(f"wall time {m['wall_time_s']:.1f} s, {m['realtime_factor']:.1f}x real time")


if __name__ == "__main__":
    raise SystemExit(main())
