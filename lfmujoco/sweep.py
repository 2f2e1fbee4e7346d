"""Design sweeps: a grid of scenario settings times seeds, run on the batched engine
locally or on a Dask cluster, with a tidy table of every run and a summary per cell.

    python -m lfmujoco.sweep --scenario current --grid segment_time=20,30,50,75 \\
        --grid current_speed=0,0.1,0.2,0.3 --seeds 20
    python -m lfmujoco.sweep --scenario current --grid payload.net_buoyancy_fraction=-0.01,-0.03,-0.1 \\
        --zip follower.kp=[5,5,5],[8,8,8] --zip follower.kd=[10,10,1],[12,12,1] --engine dask

Axes (``--grid KEY=VALUES``, one axis each; the cells are their product):

- any scenario key, dotted as in the TOML file (``formation.k``, ``leader.kp``, ``payload.side``),
  validated like the file, with errors that name the key;
- three shorthands: ``segment_time`` (also ``trajectory.segment_time``: every segment
  that long, the run as long as the segments plus the scenario's own hold at the last
  waypoint), ``current_speed`` (the
  scenario's current direction, or against the motion along -x, at that speed) and
  ``spacing`` (the formation scaled so that its nearest pair is that far apart).

VALUES is a comma-separated list of TOML values (``20,30,50``, ``"vee","column"``,
``[5,5,5],[8,8,8]``) or a range ``start:stop:step`` (stop included when it falls on a
step). ``--zip`` axes are zipped together into one axis (all the same length).

Each run's random stream comes from ``numpy.random.SeedSequence`` made from the
scenario's seed and the cell's own values, spawned once per seed: it depends only on
the cell and the seed index, not on the grid or the engine, so rerunning one cell alone
reproduces it bit for bit.

Outputs (``--out``, default ``renders/sweep-<scenario>/``): ``runs.parquet`` and
``runs.csv`` (a row per run: the grid values, the seed, status and reason, every metric
and verdict), ``cells.parquet``/``cells.csv``/``cells.md`` (per cell: mean, std, worst,
pass rates), ``scenarios/cell-NNNN.json`` (each cell's resolved scenario), heatmaps of
the pass rate over two axes and distributions across seeds. Finished runs are kept in
``parts/`` as they finish: rerunning skips them (resume), and Ctrl-C keeps them.
"""

from __future__ import annotations

import argparse
import hashlib
import itertools
import json
import logging
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

from lfmujoco.batching import group_by_structure
from lfmujoco.cli import assignment, parse_value, positive
from lfmujoco.controllers.formation import BEHIND_4_24
from lfmujoco.geometry import TeamError, resolved_contacts, team_geometry
from lfmujoco.metrics import STABILITY, cell_stats, finite, to_json
from lfmujoco.scenario import Scenario, ScenarioError, load_scenario, parse_scenario
from lfmujoco.summaries import aggregate, all_requirements_met, cells_markdown

__all__ = ["Axis", "parse_axis", "expand_grid", "cell_seeds", "run_sweep", "main", "SHORTHANDS", "SchedulerUnreachable"]

SHORTHANDS = ("segment_time", "current_speed", "spacing")


# -- axes -----------------------------------------------------------------------------------
class Axis:
    """One sweep axis: keys (several when zipped) and their values, one tuple per point."""

    def __init__(self, keys: tuple[str, ...], points: list[tuple]):
        self.keys, self.points = keys, points

    def __len__(self) -> int:
        return len(self.points)

    def __repr__(self) -> str:
        return f"Axis({self.keys}, {len(self.points)} points)"


def _split_top(text: str) -> list[str]:
    """Split on commas outside brackets and quotes."""
    parts, depth, quote, start = [], 0, None, 0
    for i, ch in enumerate(text):
        if quote:
            quote = None if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch in "[{(":
            depth += 1
        elif ch in "]})":
            depth -= 1
        elif ch == "," and depth == 0:
            parts.append(text[start:i])
            start = i + 1
    parts.append(text[start:])
    return [p.strip() for p in parts if p.strip()]


def _values(key: str, text: str) -> list:
    text = text.strip()
    if not text:
        raise ScenarioError(f"--grid {key}: no values given")
    if ":" in text and not text.startswith(("[", '"', "'")) and text.count(":") in (1, 2):
        try:
            nums = [float(v) for v in text.split(":")]
        except ValueError:
            raise ScenarioError(f"--grid {key}: a range is start:stop[:step] in numbers, got {text!r}") from None
        start, stop = nums[0], nums[1]
        step = nums[2] if len(nums) == 3 else 1.0
        if step == 0 or (stop - start) / step < 0:
            raise ScenarioError(f"--grid {key}: the range {text!r} is empty (step {step:g})")
        n = int(math.floor((stop - start) / step + 1e-9)) + 1
        if n > 10000:
            raise ScenarioError(f"--grid {key}: the range {text!r} has {n} points, more than 10000")
        vals = [start + i * step for i in range(n)]
        integral = all(v.is_integer() for v in nums)
        return [int(round(v)) if integral else round(v, 12) for v in vals]
    return [parse_value(p) for p in _split_top(text)]


def parse_axis(spec: str) -> tuple[str, list]:
    """``KEY=VALUES`` -> (key, values)."""
    key, sep, rest = spec.partition("=")
    key = key.strip()
    if not sep or not key:
        raise ScenarioError(f"--grid needs KEY=VALUES, e.g. segment_time=20,30,50; got {spec!r}")
    return key, _values(key, rest)


def expand_grid(grid: list[str], zipped: list[str]) -> list[Axis]:
    """The axes of a sweep: one per ``--grid``, and all ``--zip`` specs zipped into one."""
    axes = []
    seen = set()
    for spec in grid:
        key, vals = parse_axis(spec)
        if key in seen:
            raise ScenarioError(f"--grid {key} is given twice")
        seen.add(key)
        axes.append(Axis((key,), [(v,) for v in vals]))
    if zipped:
        pairs = [parse_axis(spec) for spec in zipped]
        lengths = {k: len(v) for k, v in pairs}
        if len(set(lengths.values())) != 1:
            raise ScenarioError(f"--zip axes must have the same number of values, got {lengths}")
        for k, _ in pairs:
            if k in seen:
                raise ScenarioError(f"--zip {k} is also a --grid axis")
            seen.add(k)
        axes.append(Axis(tuple(k for k, _ in pairs), [tuple(p) for p in zip(*(v for _, v in pairs))]))
    return axes


def cells_of(axes: list[Axis]) -> list[dict]:
    """Every cell: key -> value, in grid order (the last axis fastest)."""
    out = []
    for combo in itertools.product(*(a.points for a in axes)):
        cell = {}
        for axis, point in zip(axes, combo):
            cell.update(dict(zip(axis.keys, point)))
        out.append(cell)
    return out or [{}]


def cell_key(cell: dict) -> str:
    """A cell's identity: its canonical values, whatever grid it came from."""
    return json.dumps(cell, sort_keys=True, separators=(",", ":"))


def cell_seeds(base_seed: int, cell: dict, n: int) -> list[np.random.SeedSequence]:
    """The seed sequences of a cell's ``n`` runs: from the scenario's seed and the cell's
    values (not its place in the grid), spawned once per seed index."""
    digest = hashlib.sha256(cell_key(cell).encode()).digest()
    words = [int.from_bytes(digest[i: i + 4], "little") for i in range(0, 16, 4)]
    return np.random.SeedSequence([int(base_seed), *words]).spawn(n)


def resolve(base: Scenario, cell: dict) -> Scenario:
    """The scenario of one cell, validated; shorthands turned into scenario keys."""
    changes = {}
    for key, value in cell.items():
        if key in ("segment_time", "trajectory.segment_time"):
            tr = base.trajectory
            if tr.segment_times is None:
                raise ScenarioError("segment_time needs a scenario with waypoints (this one has a goal)")
            if not isinstance(value, (int, float)) or isinstance(value, bool) or value <= 0:
                raise ScenarioError(f"--grid segment_time: every value must be a number > 0, got {value!r}")
            hold = base.duration - tr.duration
            changes["trajectory.segment_times"] = [float(value)] * len(tr.segment_times)
            changes["duration"] = float(value) * len(tr.segment_times) + max(hold, 0.0)
        elif key == "current_speed":
            if not isinstance(value, (int, float)) or isinstance(value, bool) or value < 0:
                raise ScenarioError(f"--grid current_speed: every value must be a number >= 0 (m/s), got {value!r}")
            c = np.array(base.current, dtype=float)
            unit = c / np.linalg.norm(c) if np.linalg.norm(c) > 0 else np.array([-1.0, 0.0, 0.0])
            changes["current"] = (unit * float(value)).tolist()
        elif key == "spacing":
            if not isinstance(value, (int, float)) or isinstance(value, bool) or value <= 0:
                raise ScenarioError(f"--grid spacing: every value must be a number > 0 (m), got {value!r}")
            changes.update(_spacing(base, float(value)))
        else:
            changes[key] = value
    try:
        sc = base.replace(**changes) if changes else base
    except ScenarioError as exc:
        keys = ", ".join(cell) or "the scenario"
        raise ScenarioError(f"cell {cell_key(cell)}: {exc} (from --grid {keys})") from None
    try:
        team_geometry(sc)
        resolved_contacts(sc)
    except TeamError as exc:
        raise ScenarioError(f"cell {cell_key(cell)}: {exc}") from None
    return sc


def _spacing(base: Scenario, d: float) -> dict:
    f = base.formation
    if f.shape is not None:
        return {"formation.spacing": d}
    g = team_geometry(base)
    xy = g.stations[:, :2]
    dists = [np.linalg.norm(xy[i] - xy[j]) for i in range(len(xy)) for j in range(i + 1, len(xy))]
    if not dists:
        raise ScenarioError("--grid spacing needs a team of two or more hulls")
    scale = d / min(dists)
    if f.followers is not None:
        return {"formation.followers": [dict(s.model_dump(exclude_unset=True), offset=[s.offset[0] * scale,
                                        s.offset[1] * scale, s.offset[2]]) for s in f.followers]}
    off = f.offset if f.offset is not None else tuple(float(v) for v in BEHIND_4_24)
    return {"formation.offset": [off[0] * scale, off[1] * scale, off[2]]}


# -- one chunk of runs (what a worker does) -----------------------------------------------
def run_chunk(jobs: list[dict], nthread: int = 1) -> list[dict]:
    """Run ``jobs`` (each: scenario dict, cell, seed index, seed-sequence state) and
    return their rows. Runs that share a structure are stepped as one batch; a run
    that fails or diverges is a row with its reason."""
    from lfmujoco.loop import simulate_batch  # MuJoCo loads only where runs are stepped, not for --help

    scenarios = [parse_scenario(j["scenario"]) for j in jobs]
    seeds = [np.random.SeedSequence(j["entropy"], spawn_key=tuple(j["spawn_key"])) for j in jobs]
    rows: list = [None] * len(jobs)
    for idx in group_by_structure(scenarios):
        t0 = time.perf_counter()
        try:
            results = simulate_batch([scenarios[i] for i in idx], seeds=[seeds[i] for i in idx], progress=False,
                                     log=None, nthread=nthread)
        except KeyboardInterrupt:
            raise
        except Exception as exc:  # a failed run is a row with its reason; the sweep goes on
            for i in idx:
                rows[i] = _row(jobs[i], None, "failed", f"{type(exc).__name__}: {str(exc).splitlines()[0]}",
                               time.perf_counter() - t0)
            continue
        for i, res in zip(idx, results):
            rows[i] = _row(jobs[i], res.metrics, res.status, res.reason, res.wall_time_s / len(idx))
    return rows


def _flatten(obj, prefix: str, out: dict) -> None:
    if isinstance(obj, dict):
        for k, v in obj.items():
            _flatten(v, f"{prefix}.{k}" if prefix else str(k), out)
    elif isinstance(obj, (list, tuple)):
        if all(not isinstance(v, (dict, list)) for v in obj):
            for i, v in enumerate(obj):
                out[f"{prefix}.{i}"] = v
        else:
            for i, v in enumerate(obj):
                _flatten(v, f"{prefix}.{i}", out)
    else:
        out[prefix] = obj


def _row(job: dict, metrics: dict | None, status: str, reason: str | None, wall: float) -> dict:
    row = {"cell": job["cell_index"], "cell_key": job["cell_key"], "seed_index": job["seed_index"],
           "status": status, "reason": reason or "", "wall_time_s": wall}
    for k, v in job["cell"].items():
        row[f"grid.{k}"] = json.dumps(v) if isinstance(v, (list, dict)) else v
    if metrics is not None:
        flat: dict = {}
        _flatten({k: v for k, v in metrics.items() if k not in ("wall_time_s", "realtime_factor", "team")}, "", flat)
        for k, v in flat.items():
            if isinstance(v, bool) or v is None or isinstance(v, (int, float, str)):
                row[f"m.{k}"] = v
        row["all_requirements"] = all_requirements_met(metrics)
        if "payload" in metrics:
            row["payload_stable"] = bool(metrics["payload"]["stable"])
            row["payload_rigging_ok"] = bool(metrics["payload"]["rigging_ok"])
            row["payload_safe"] = bool(metrics["payload"]["safe"])
    else:
        row["all_requirements"] = False
    return row


# -- the sweep --------------------------------------------------------------------------------
def plan(base: Scenario, axes: list[Axis], n_seeds: int) -> tuple[list[dict], list[dict]]:
    """Every cell (validated) and every run of the sweep, before anything runs."""
    cells, jobs = [], []
    for i, cell in enumerate(cells_of(axes)):
        sc = resolve(base, cell)
        cells.append({"index": i, "cell": cell, "key": cell_key(cell), "scenario": sc})
        for s, seq in enumerate(cell_seeds(base.seed, cell, n_seeds)):
            jobs.append({"cell_index": i, "cell": cell, "cell_key": cell_key(cell), "seed_index": s,
                         "scenario": sc.model_dump(mode="json", exclude_unset=True),
                         "entropy": seq.entropy, "spawn_key": list(seq.spawn_key)})
    return cells, jobs


def _job_id(job: dict) -> str:
    return hashlib.sha256(f"{job['cell_key']}|{job['seed_index']}|{json.dumps(job['scenario'], sort_keys=True)}"
                          .encode()).hexdigest()[:16]


def _finished(parts: Path) -> dict:
    """The rows already in ``parts/`` (job id -> row): what a resumed sweep skips."""
    done = {}
    torn = 0
    for f in parts.glob("*.jsonl"):
        for line in f.read_text().splitlines():
            if line.strip():
                try:
                    row = json.loads(line)
                except json.JSONDecodeError:  # a worker killed mid-write: that run is run again
                    torn += 1
                    continue
                done[row["job_id"]] = row
    if torn:
        print(f"lfmujoco sweep: {torn} unreadable line(s) in {parts} (a run cut short); those runs are rerun",
              file=sys.stderr)
    return done


def run_sweep(base: Scenario, axes: list[Axis], n_seeds: int, out: Path, *, engine: str = "local",
              jobs: int | None = None, address: str | None = None, chunk: int = 16, progress: bool = True,
              heatmap: tuple[str, str] | None = None, connect_timeout: float = 30.0) -> dict:
    """Run a sweep into ``out``; return a summary dict. See the module docstring.

    Raises
    ------
    SchedulerUnreachable
        When no Dask scheduler answers at ``address`` within ``connect_timeout`` s."""
    from tqdm import tqdm

    cells, work = plan(base, axes, n_seeds)
    out = Path(out)
    parts = out / "parts"
    parts.mkdir(parents=True, exist_ok=True)
    (out / "scenarios").mkdir(exist_ok=True)
    for c in cells:
        (out / "scenarios" / f"cell-{c['index']:04d}.json").write_text(
            json.dumps({"cell": c["cell"], "scenario": c["scenario"].model_dump(mode="json")}, indent=2) + "\n")
    done = _finished(parts)
    todo = [j for j in work if _job_id(j) not in done]
    skipped = len(work) - len(todo)
    jobs = jobs or os.cpu_count() or 1
    # chunks of one structure, so that each is one batch on its worker
    by_struct = [[todo[i] for i in idx] for idx in group_by_structure([parse_scenario(j["scenario"]) for j in todo])]
    chunks = [group[i: i + chunk] for group in by_struct for i in range(0, len(group), chunk)]
    bar = tqdm(total=len(work), initial=skipped, desc="sweep", unit="run", disable=not progress)
    interrupted = False
    t0 = time.perf_counter()

    def keep(rows, n):
        with open(parts / f"part-{n:06d}-{os.getpid()}.jsonl", "a") as fh:
            for job, row in zip(chunk_jobs[n], rows):
                row = finite(dict(row, job_id=_job_id(job)))  # as a resumed sweep reads it back
                done[row["job_id"]] = row
                fh.write(json.dumps(row, allow_nan=False) + "\n")
        bar.update(len(rows))

    chunk_jobs = dict(enumerate(chunks))
    try:
        if engine == "local":
            for n, ch in chunk_jobs.items():
                keep(run_chunk(ch, nthread=jobs), n)
        elif engine == "dask":
            keep_rows = _run_dask(chunk_jobs, address=address, workers=jobs, connect_timeout=connect_timeout)
            for n, rows in keep_rows:
                keep(rows, n)
        else:
            raise ScenarioError(f"--engine must be 'local' or 'dask', got {engine!r}")
    except KeyboardInterrupt:
        interrupted = True
    finally:
        bar.close()
    rows = [done[_job_id(j)] for j in work if _job_id(j) in done]
    summary = write_results(rows, cells, axes, out, partial=interrupted, heatmap=heatmap)
    summary.update({"runs": len(work), "finished": len(rows), "skipped_finished": skipped, "interrupted": interrupted,
                    "wall_time_s": time.perf_counter() - t0, "engine": engine})
    (out / "sweep.json").write_text(to_json(summary, indent=2) + "\n")
    return summary


class SchedulerUnreachable(ConnectionError):
    """No Dask scheduler answered at ``--address`` in time (a one-line message for the user)."""


def _run_dask(chunk_jobs: dict, *, address: str | None, workers: int, connect_timeout: float = 30.0):
    """Yield (chunk number, rows) as a Dask cluster finishes them."""
    from dask.distributed import Client, LocalCluster, as_completed

    # the scheduler's and workers' INFO lines would drown the progress bar
    quiet = logging.getLogger("distributed")
    level = quiet.level
    quiet.setLevel(logging.WARNING)
    cluster = None
    if address is None:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                               silence_logs=logging.WARNING)
        client = Client(cluster)
    else:
        try:
            client = Client(address, timeout=connect_timeout)
        except (OSError, TimeoutError) as exc:  # distributed raises OSError("Timed out trying to connect ...")
            quiet.setLevel(level)
            raise SchedulerUnreachable(
                f"--address {address}: no Dask scheduler answered within {connect_timeout:g} s ({type(exc).__name__}); "
                "start one with `dask scheduler` (and workers with `dask worker ADDRESS`), check the address, "
                "or raise --connect-timeout") from None
    try:
        futures = {client.submit(run_chunk, ch, 1, pure=False): n for n, ch in chunk_jobs.items()}
        try:
            for fut in as_completed(futures):
                yield futures[fut], fut.result()
        except KeyboardInterrupt:
            client.cancel(list(futures))
            raise
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
        quiet.setLevel(level)


# -- results ----------------------------------------------------------------------------------
# The per-cell statistics (mean, std, worst) are those the metric groups declare
# (lfmujoco.metrics.cell_stats).


def write_results(rows: list[dict], cells: list[dict], axes: list[Axis], out: Path, *, partial: bool = False,
                  heatmap=None) -> dict:
    """runs.parquet/.csv, cells.parquet/.csv/.md, heatmaps and distributions."""
    import pyarrow as pa
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    out = Path(out)
    columns = sorted({k for r in rows for k in r}, key=lambda k: (not k.startswith(("cell", "seed", "grid")), k))
    rows = _uniform_grid_columns(rows)
    table = pa.Table.from_pylist([{k: r.get(k) for k in columns} for r in rows]) if rows else pa.table({})
    if rows:
        pq.write_table(table, out / "runs.parquet")
        pacsv.write_csv(table, out / "runs.csv")
    stats = cell_stats({k for r in rows for k in r})  # column -> the worst extreme
    verdicts = sorted({k for r in rows for k in r if k.startswith("m.requirements.")}) + [
        "all_requirements", "payload_stable", "payload_rigging_ok", "payload_safe"]
    summary_rows = []
    for c in cells:
        mine = [r for r in rows if r["cell"] == c["index"]]
        s = {"cell": c["index"], **{f"grid.{k}": (json.dumps(v) if isinstance(v, (list, dict)) else v)
                                    for k, v in c["cell"].items()}, "runs": len(mine),
             "completed": sum(r["status"] == "completed" for r in mine)}
        for col, worst in stats.items():
            agg = aggregate([r.get(col) for r in mine], worst)
            s.update({f"{col}.{k}": agg[k] for k in ("mean", "std", "worst")})
        for col in verdicts:
            vals = [r.get(col) for r in mine if r.get(col) is not None]
            s[f"pass.{col.removeprefix('m.requirements.')}"] = float(np.mean([bool(v) for v in vals])) if vals else None
        summary_rows.append(s)
    summary_rows = _uniform_grid_columns(summary_rows)
    ctable = pa.Table.from_pylist(summary_rows)
    pq.write_table(ctable, out / "cells.parquet")
    pacsv.write_csv(ctable, out / "cells.csv")
    (out / "cells.md").write_text(cells_markdown(summary_rows, partial))
    figures = []
    if rows:
        figures = _figures(rows, summary_rows, cells, axes, out, heatmap)
    return {"cells": len(cells), "partial": partial, "figures": [str(f.name) for f in figures],
            "pass_all": {s["cell"]: s.get("pass.all_requirements") for s in summary_rows}}


def _uniform_grid_columns(rows: list[dict]) -> list[dict]:
    """Rows whose ``grid.*`` columns each hold one type: an axis that mixes numbers and lists
    (``1.0,[1.0,2.0,0.5]``) is written as JSON text throughout, a column Parquet can hold."""
    def types(k):
        return {type(r[k]) for r in rows if r.get(k) is not None}

    mixed = {k for k in {k for r in rows for k in r if k.startswith("grid.")}
             if len(types(k)) > 1 and not types(k) <= {int, float}}
    if not mixed:
        return rows
    return [{k: (json.dumps(v) if k in mixed and not isinstance(v, str) else v) for k, v in r.items()} for r in rows]


def _figures(rows, summary_rows, cells, axes, out: Path, heatmap) -> list[Path]:
    paths = []
    keys = [k for a in axes for k in a.keys]
    if heatmap is None and len(axes) >= 2:
        heatmap = (axes[0].keys[0], axes[1].keys[0])
    if heatmap is not None:
        kx, ky = heatmap
        if kx not in keys or ky not in keys:
            raise ScenarioError(f"--heatmap {kx},{ky}: both must be sweep keys, from {keys}")
        paths += _heatmaps(summary_rows, cells, keys, kx, ky, out)
    paths.append(_distributions(rows, cells, out))
    return paths


#: Heatmap panels drawn side by side, one per value of the other axes; beyond this many
#: the other axes are averaged over in one panel.
MAX_PANELS = 6


def _heatmaps(summary_rows, cells, keys, kx, ky, out: Path) -> list[Path]:
    """Pass rate over (kx, ky): one panel per combination of the other axes' values."""
    from matplotlib.figure import Figure

    other = [k for k in keys if k not in (kx, ky)]

    def label(c):
        return ", ".join(f"{k} = {json.dumps(c['cell'][k])}" for k in other)

    xs = list(dict.fromkeys(json.dumps(c["cell"][kx]) for c in cells))
    ys = list(dict.fromkeys(json.dumps(c["cell"][ky]) for c in cells))
    panels = list(dict.fromkeys(label(c) for c in cells))
    averaged = len(panels) > MAX_PANELS
    if averaged:
        panels = [f"mean over {', '.join(other)}"]
    paths = []
    for verdict in ("all_requirements", "payload_safe", "payload_stable"):
        grids = {p: [[[] for _ in xs] for _ in ys] for p in panels}
        for s, c in zip(summary_rows, cells):
            v = s.get(f"pass.{verdict}")
            if v is not None:
                p = panels[0] if averaged else label(c)
                grids[p][ys.index(json.dumps(c["cell"][ky]))][xs.index(json.dumps(c["cell"][kx]))].append(v)
        values = {p: np.array([[np.mean(v) if v else np.nan for v in row] for row in g]) for p, g in grids.items()}
        if all(np.all(np.isnan(v)) for v in values.values()):
            continue
        fig = Figure(figsize=(len(panels) * (1.0 * len(xs) + 1.5) + 1.5, 0.7 * len(ys) + 2.5), layout="constrained")
        axes = np.atleast_1d(fig.subplots(1, len(panels), sharey=True, squeeze=False)[0])
        for ax, p in zip(axes, panels):
            grid = values[p]
            im = ax.imshow(grid, vmin=0, vmax=1, cmap="RdYlGn", origin="lower", aspect="auto")
            for i in range(len(ys)):
                for j in range(len(xs)):
                    if np.isfinite(grid[i, j]):
                        ax.text(j, i, f"{grid[i, j]:.0%}", ha="center", va="center", fontsize=9)
            ax.set_xticks(range(len(xs)), xs)
            ax.set_yticks(range(len(ys)), ys)
            ax.set_xlabel(kx)
            ax.set_title(p, fontsize="small")
        axes[0].set_ylabel(ky)
        fig.suptitle(f"pass rate: {verdict.replace('_', ' ')}")
        fig.colorbar(im, ax=list(axes), label="fraction of runs")
        path = out / f"heatmap_{verdict}.png"
        fig.savefig(path, dpi=110)
        fig.clear()
        paths.append(path)
    return paths


def _distributions(rows, cells, out: Path) -> Path:
    """Box plots across seeds, per cell: the leader's RMSEs and the payload's peak tilt,
    each with its threshold."""
    from matplotlib.figure import Figure

    panels = [("m.leader.rmse_m.x", "leader RMSE x (m)", "leader_rmse_m"),
              ("m.leader.rmse_m.y", "leader RMSE y (m)", "leader_rmse_m")]
    if any(r.get("m.payload.max_tilt_deg") is not None for r in rows):
        panels.append(("m.payload.max_tilt_deg", "payload peak tilt (deg)", None))
    sc = cells[0]["scenario"]
    fig = Figure(figsize=(max(6.0, 0.45 * len(cells) + 2), 2.6 * len(panels)), layout="constrained")
    axes = fig.subplots(len(panels), 1, sharex=True, squeeze=False)[:, 0]
    for ax, (col, name, limit) in zip(axes, panels):
        data = [[r[col] for r in rows if r["cell"] == c["index"] and r.get(col) is not None] for c in cells]
        ax.boxplot([d if d else [np.nan] for d in data], tick_labels=[str(c["index"]) for c in cells])
        line = getattr(sc.requirements, limit) if limit else STABILITY["max_tilt_deg"]
        ax.axhline(line, color="r", linestyle="--", linewidth=1.0, label=f"limit {line:g}")
        ax.set_ylabel(name)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize="x-small")
    axes[0].set_title("Across seeds, per cell")
    axes[-1].set_xlabel("cell (cells.md lists their values)")
    path = out / "distributions.png"
    fig.savefig(path, dpi=110)
    fig.clear()
    return path



# -- command line ------------------------------------------------------------------------------
def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m lfmujoco.sweep", description=__doc__.split("\n\n")[0])
    p.add_argument("--scenario", required=True, metavar="NAME|FILE.toml")
    p.add_argument("--grid", action="append", default=[], metavar="KEY=VALUES", help="an axis (repeatable)")
    p.add_argument("--zip", action="append", default=[], metavar="KEY=VALUES",
                   help="axes zipped together into one (repeatable, same lengths)")
    p.add_argument("--seeds", type=positive(int), default=1, help="runs per cell (default 1)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="fixed override (repeatable)")
    p.add_argument("--engine", choices=("local", "dask"), default="local")
    p.add_argument("--address", help="a running Dask scheduler, tcp://host:port (implies --engine dask)")
    p.add_argument("--connect-timeout", type=positive(float), default=30.0, metavar="S",
                   help="seconds to wait for the --address scheduler to answer (default 30)")
    p.add_argument("--jobs", type=positive(int), help="threads (local) or workers (dask LocalCluster); default cores")
    p.add_argument("--chunk", type=positive(int), default=16, help="runs per task (default 16)")
    p.add_argument("--heatmap", help="KEY_X,KEY_Y: the axes of the pass-rate heatmaps (default the first two)")
    p.add_argument("--out", type=Path, help="output folder (default renders/sweep-<scenario>/); rerun to resume")
    p.add_argument("--quiet", action="store_true")
    return p


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        overrides = dict(assignment(s) for s in args.set)
        base = load_scenario(args.scenario, overrides)
        if base.variant:
            raise ScenarioError(f"{base.name!r} has [[variant]] tables; sweep a scenario without them")
        axes = expand_grid(args.grid, args.zip)
        heatmap = None
        if args.heatmap:
            parts = [s.strip() for s in args.heatmap.split(",")]
            if len(parts) != 2:
                raise ScenarioError(f"--heatmap needs KEY_X,KEY_Y, got {args.heatmap!r}")
            keys = [k for a in axes for k in a.keys]
            if any(k not in keys for k in parts):
                raise ScenarioError(f"--heatmap {args.heatmap}: both keys must be sweep axes, from {keys}")
            heatmap = tuple(parts)
        plan(base, axes, 1)  # every cell validated before anything runs
    except (ScenarioError, argparse.ArgumentTypeError) as exc:
        parser.error(str(exc))
    out = args.out or Path.cwd() / "renders" / f"sweep-{base.name}"
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        print(f"{parser.prog}: error: --out {out}: cannot create it ({exc.strerror})", file=sys.stderr)
        return 2
    engine = "dask" if args.address else args.engine
    try:
        summary = run_sweep(base, axes, args.seeds, out, engine=engine, jobs=args.jobs, address=args.address,
                            chunk=args.chunk, progress=not args.quiet, heatmap=heatmap,
                            connect_timeout=args.connect_timeout)
    except SchedulerUnreachable as exc:
        print(f"{parser.prog}: error: {exc}", file=sys.stderr)
        return 2
    print((out / "cells.md").read_text())
    print(f"lfmujoco sweep: {summary['finished']}/{summary['runs']} runs ({summary['skipped_finished']} already "
          f"done) in {summary['wall_time_s']:.1f} s -> {out}", file=sys.stderr)
    if summary["interrupted"]:
        print(f"{parser.prog}: interrupted; the finished runs are kept (rerun to resume)", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
