"""The waves study of issue 33: Hs x mission depth x wave heading on ``current``'s mission,
10 seeds a cell, beside the same mission in calm water (docs/sea.md, "The study").

    python examples/waves_study.py                       # 24 cells + the calm baseline, 10 seeds, 200 s
    python examples/waves_study.py --seeds 3 --duration 60 --out renders/waves-study-quick
    python examples/waves_study.py --plot-only docs/images/waves_study.csv --figure /tmp/w.png

The grid is two sweeps of ``lfmujoco.sweep`` (docs/sweeps.md), which this script runs and
then tabulates:

- **waves**: examples/waves_study.toml (``waves`` without its variants, the seabed the
  scene's, 20 m below the team) over ``sea.waves.hs_m`` (0.5, 1, 2, 3 m) x
  ``sea.waves.mission_depth_m`` (10, 20, 40 m) x ``sea.waves.heading_deg`` (0: astern,
  90: beam), the commands in that file's header;
- **calm**: the built-in ``current``, the same mission without ``[sea.waves]`` (the Hs 0
  column of every depth: without waves the depth changes nothing).

The sweep tool takes one scenario and a product of axes; it cannot put a run without a
table (the calm baseline) in the same grid, hence two sweeps and this script. Each sweep
resumes: rerunning skips the runs already done, so a rerun only redraws the table.

Writes, in ``--out`` (default renders/waves-study/): the two sweeps' folders (``waves/``,
``calm/``: runs.csv, cells.csv, ...), and the study's own cells, ``waves_study.csv``,
``waves_study.json`` and ``waves_study.md`` (means over the seeds; the CSV and JSON also
the std and the worst), and the figure ``waves_study.png``.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from pathlib import Path

import numpy as np

from lfmujoco.metrics import STABILITY
from lfmujoco.scenario import load_scenario
from lfmujoco.summaries import aggregate
from lfmujoco.sweep import Axis, expand_grid, run_sweep

HERE = Path(__file__).resolve().parent
BASE = HERE / "waves_study.toml"
BASELINE = "current"  # the same mission without [sea.waves]
HS_M = (0.5, 1.0, 2.0, 3.0)
DEPTHS_M = (10.0, 20.0, 40.0)
#: heading_deg -> its name: the direction of travel from +x; the first leg runs along +x
HEADINGS = {0.0: "astern", 90.0: "beam"}
SEEDS = 10

#: the study's columns: (name, metric key in a sweep's runs, what it is, worst extreme)
METRICS = (
    ("orbital_payload_mps", "m.sea.waves.orbital_velocity_rms_mps.payload", "RMS orbital velocity at the payload, m/s",
     "max"),
    ("leader_rmse_x_m", "m.leader.rmse_m.x", "leader RMSE x, m", "max"),
    ("leader_rmse_y_m", "m.leader.rmse_m.y", "leader RMSE y, m", "max"),
    ("station_error_m", "m.followers.0.station_keeping.max_error_m", "follower's largest station error after settling, m",
     "max"),
    ("tilt_deg", "m.payload.max_tilt_deg", "payload's largest tilt, deg", "max"),
    ("daf", "m.payload.max_daf", "largest dynamic amplification factor, peak / static tension", "max"),
    ("slack_leader_cable", "m.payload.cables.0.slack_fraction", "fraction of the run the leader's sling is slack",
     "max"),
    ("slack_follower_cable", "m.payload.cables.1.slack_fraction", "fraction of the run the follower's sling is slack",
     "max"),
    ("longest_all_slack_s", "m.payload.longest_all_slack_s", "longest time both slings are slack at once, s", "max"),
    ("snaps", "m.payload.snaps", "snap loads (slack to taut), both slings", "max"),
    ("thrust_rate_follower_N_per_s", "m.followers.0.thrust_rate_rms_N_per_s.horizontal_mean",
     "follower's thrust rate, RMS, horizontal thrusters' mean, N/s", "max"),
    ("thrust_rate_leader_N_per_s", "m.leader.thrust_rate_rms_N_per_s.horizontal_mean",
     "leader's thrust rate, RMS, horizontal thrusters' mean, N/s", "max"),
    ("stable", "payload_stable", "fraction of seeds whose payload ride is stable", "min"),
)


def grid_args() -> list[str]:
    """The waves sweep's ``--grid`` arguments."""
    return [f"sea.waves.hs_m={','.join(f'{v:g}' for v in HS_M)}",
            f"sea.waves.mission_depth_m={','.join(f'{v:g}' for v in DEPTHS_M)}",
            f"sea.waves.heading_deg={','.join(f'{v:g}' for v in HEADINGS)}"]


def study_axes() -> list[Axis]:
    return expand_grid(grid_args(), [])


def scenarios(duration: float | None = None):
    """The two sweeps' base scenarios: (waves, calm)."""
    over = {} if duration is None else {"duration": duration}
    return load_scenario(str(BASE), over), load_scenario(BASELINE, over)


def cells_from_rows(rows: list[dict], depth=None, hs=None, heading=None) -> list[dict]:
    """The study's cells from a sweep's rows: one per distinct grid point, means over the
    completed seeds (and std, worst)."""
    groups: dict = {}
    for r in rows:
        groups.setdefault(r["cell"], []).append(r)
    out = []
    for _, mine in sorted(groups.items()):
        r0 = mine[0]
        done = [r for r in mine if r["status"] == "completed"]
        cell = {"hs_m": r0.get("grid.sea.waves.hs_m", hs), "mission_depth_m": r0.get("grid.sea.waves.mission_depth_m", depth),
                "heading_deg": r0.get("grid.sea.waves.heading_deg", heading), "runs": len(mine), "completed": len(done)}
        cell["heading"] = HEADINGS.get(cell["heading_deg"], "calm") if cell["heading_deg"] is not None else "calm"
        for name, key, _, worst in METRICS:
            vals = [None if r.get(key) is None else float(r[key]) for r in done]
            agg = aggregate(vals, worst)
            cell[name], cell[f"{name}.std"], cell[f"{name}.worst"] = agg["mean"], agg["std"], agg["worst"]
        out.append(cell)
    return out


def _rows(folder: Path) -> list[dict]:
    import pyarrow.parquet as pq

    return pq.read_table(folder / "runs.parquet").to_pylist()


def _fmt(v, spec):
    return "n/a" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, spec)


def table(cells: list[dict]) -> str:
    """The Markdown table of docs/sea.md: per depth, the calm row first, then Hs by heading."""
    head = ("| depth (m) | Hs (m) | heading | orbital at payload (m/s) | leader RMSE x / y (m) | station error (m) | "
            "tilt (deg) | DAF | slack: leader's / follower's sling | both slack, longest (s) | snaps | "
            "thrust rate, follower / leader (N/s) | stable |")
    lines = [head, "|" + "|".join(["---"] * 13) + "|"]
    calm = [c for c in cells if c["heading"] == "calm"]
    waves = [c for c in cells if c["heading"] != "calm"]
    for d in DEPTHS_M:
        rows = [dict(c, mission_depth_m=d) for c in calm] + sorted(
            (c for c in waves if c["mission_depth_m"] == d), key=lambda c: (c["hs_m"], c["heading_deg"]))
        for c in rows:
            hs = "0 (calm)" if c["heading"] == "calm" else f"{c['hs_m']:g}"
            lines.append(
                f"| {d:g} | {hs} | {c['heading'] if c['heading'] != 'calm' else '-'} | "
                f"{_fmt(c['orbital_payload_mps'], '.3f') if c['heading'] != 'calm' else '0'} | "
                f"{_fmt(c['leader_rmse_x_m'], '.2f')} / {_fmt(c['leader_rmse_y_m'], '.2f')} | "
                f"{_fmt(c['station_error_m'], '.3f')} | {_fmt(c['tilt_deg'], '.1f')} | {_fmt(c['daf'], '.1f')} | "
                f"{_fmt(c['slack_leader_cable'], '.0%')} / {_fmt(c['slack_follower_cable'], '.0%')} | "
                f"{_fmt(c['longest_all_slack_s'], '.1f')} | {_fmt(c['snaps'], '.0f')} | "
                f"{_fmt(c['thrust_rate_follower_N_per_s'], '.0f')} / {_fmt(c['thrust_rate_leader_N_per_s'], '.0f')} | "
                f"{_fmt(c['stable'], '.0%')} |")
    return "\n".join(lines)


def figure(cells: list[dict], path: Path) -> Path:
    """Each metric against Hs, a line per depth (colour) and heading (solid astern, dashed
    beam), the calm mission at Hs 0."""
    from matplotlib.figure import Figure

    panels = [("leader_rmse_x_m", "leader RMSE x (m)"), ("station_error_m", "station error (m)"),
              ("tilt_deg", "payload tilt, peak (deg)"), ("daf", "DAF, peak"),
              ("slack_follower_cable", "follower's sling slack, fraction of the run"),
              ("thrust_rate_follower_N_per_s", "follower thrust rate (N/s)")]
    calm = next((c for c in cells if c["heading"] == "calm"), None)
    colours = dict(zip(DEPTHS_M, ("tab:red", "tab:blue", "tab:green")))
    fig = Figure(figsize=(10.5, 6.0), layout="constrained")
    axes = fig.subplots(2, 3).ravel()
    for ax, (key, label) in zip(axes, panels):
        for d in DEPTHS_M:
            for hd, name in HEADINGS.items():
                mine = sorted((c for c in cells if c["mission_depth_m"] == d and c["heading_deg"] == hd),
                              key=lambda c: c["hs_m"])
                xs = ([0.0] if calm else []) + [c["hs_m"] for c in mine]
                ys = ([calm[key]] if calm else []) + [c[key] for c in mine]
                ys = [np.nan if y is None else y for y in ys]
                ax.plot(xs, ys, color=colours[d], linestyle="-" if name == "astern" else "--", marker="o",
                        markersize=3, label=f"{d:g} m, {name}")
        if key == "tilt_deg":
            limit = ax.axhline(STABILITY["max_tilt_deg"], color="k", linestyle=":", linewidth=1.0,
                               label=f"stability limit {STABILITY['max_tilt_deg']:g} deg")
            ax.legend(handles=[limit], fontsize="x-small", loc="upper left")
        if not key.startswith("slack"):  # from 0, so that a seed's noise does not pass for an effect
            ax.set_ylim(bottom=0.0)
        ax.set_xlabel("Hs (m); 0: calm")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize="x-small", ncol=2)
    fig.suptitle("current's mission in JONSWAP seas, Tp 8 s: means over the seeds; solid astern, dashed beam "
                 "(examples/waves_study.py)",
                 fontsize="medium")
    fig.savefig(path, dpi=80)
    fig.clear()
    return path


def write(cells: list[dict], out: Path, fig_path: Path | None = None) -> None:
    out.mkdir(parents=True, exist_ok=True)
    (out / "waves_study.json").write_text(json.dumps(
        {"metrics": {name: {"key": key, "what": what} for name, key, what, _ in METRICS}, "cells": cells},
        indent=1, allow_nan=False) + "\n")
    columns = list(cells[0])
    with open(out / "waves_study.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, columns)
        w.writeheader()
        for c in cells:
            w.writerow({k: ("" if c[k] is None else c[k]) for k in columns})
    text = table(cells)
    (out / "waves_study.md").write_text(text + "\n")
    figure(cells, fig_path or out / "waves_study.png")
    print(text)


def read_csv(path: Path) -> list[dict]:
    """The study's cells back from its waves_study.csv."""
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    out = []
    for r in rows:
        c = {}
        for k, v in r.items():
            if k == "heading":
                c[k] = v
            elif v == "":
                c[k] = None
            else:
                c[k] = float(v)
        out.append(c)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=SEEDS, help=f"runs per cell (default {SEEDS})")
    ap.add_argument("--duration", type=float, help="simulated time, s (default the scenario's, 200 s)")
    ap.add_argument("--jobs", type=int, help="threads stepping a batch (default cores)")
    ap.add_argument("--out", type=Path, default=Path("renders/waves-study"))
    ap.add_argument("--figure", type=Path, help="where to draw the figure (default OUT/waves_study.png)")
    ap.add_argument("--plot-only", type=Path, metavar="CSV", help="redraw the table and figure from a waves_study.csv")
    ap.add_argument("--quiet", action="store_true")
    a = ap.parse_args(argv)
    if a.seeds < 1 or (a.duration is not None and a.duration <= 0) or (a.jobs is not None and a.jobs < 1):
        ap.error("--seeds and --jobs must be >= 1 and --duration > 0")
    if a.plot_only:
        cells = read_csv(a.plot_only)
        print(table(cells))
        figure(cells, a.figure or a.plot_only.with_suffix(".png"))
        return 0
    waves, calm = scenarios(a.duration)
    summaries = {}
    for name, base, axes in (("calm", calm, []), ("waves", waves, study_axes())):
        n = a.seeds * math.prod(len(ax) for ax in axes)
        print(f"waves study: {name}, {n} runs of {base.duration:g} s", file=sys.stderr, flush=True)
        summaries[name] = run_sweep(base, axes, a.seeds, a.out / name, jobs=a.jobs, progress=not a.quiet)
        print(f"waves study: {name} done in {summaries[name]['wall_time_s']:.1f} s", file=sys.stderr, flush=True)
    cells = cells_from_rows(_rows(a.out / "calm"), hs=0.0) + cells_from_rows(_rows(a.out / "waves"))
    write(cells, a.out, a.figure)
    return 0


if __name__ == "__main__":
    sys.exit(main())
