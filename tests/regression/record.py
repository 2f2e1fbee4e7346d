"""Every built-in result, recorded and compared bit for bit: the guard for refactors.

``python tests/regression/record.py --write`` runs every built-in scenario (every
variant; seeds 0-2 where a scenario draws random numbers; ``nominal`` also without its
payload, the paper's Table 7 setting) and a small sweep, and writes their
``metrics.json`` dicts, less the wall-clock times, to ``golden.json`` beside this file.
Without ``--write`` it runs the same cases and compares them with that file, exactly:
the floats are written with ``repr``, so equal text is equal bits. It prints each case
that differs, with the first keys that differ, and exits 1 if any do. What is new (a
scenario, or a metric key, that the file does not have) is listed, and is no failure:
a new feature may add results, but must not move the old ones.

Record on the commit before a change that must not move any result, compare after it.
A change meant to move results (a new physical model, say) records anew, in a commit
of its own, with the reason in its message.

The last bits of a run depend on the machine: OpenBLAS picks its kernels (and their
order of summation) for the CPU it finds, and NumPy has AVX-512 loops for some
functions. A difference in the last bit grows, in runs whose cables go slack and snap
taut, into one in the third digit of the energy. ``golden.json`` was recorded with
OpenBLAS's Haswell kernels and NumPy without its AVX-512 loops, so the script runs with
those (``PINNED``) on any x86-64 machine with AVX2, unless the variables are set
already. Run in a process that has imported NumPy already (the suite), it cannot pin
them: the suite runs it in a process of its own (``run_pinned``).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
from pathlib import Path

GOLDEN = Path(__file__).with_name("golden.json")
RANDOM_SEEDS = (0, 1, 2)
#: Keys that measure the machine, not the simulation.
_CLOCK_KEYS = {"wall_time_s", "wall_s", "realtime_factor", "steps_per_s"}
#: The numerical environment golden.json was recorded in (read when NumPy is imported).
PINNED = {"OPENBLAS_CORETYPE": "Haswell", "NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512_ICL AVX512_SPR"}


def pinned_environment(env=None) -> dict:
    """``env`` (default this process's) with ``PINNED`` added where it is not set, on an
    x86-64 machine with AVX2 and FMA (which the Haswell kernels need); else unchanged."""
    env = dict(os.environ if env is None else env)
    if platform.machine().lower() in ("x86_64", "amd64") and _has_avx2():
        for key, value in PINNED.items():
            env.setdefault(key, value)
    return env


def _has_avx2() -> bool:
    try:
        flags = Path("/proc/cpuinfo").read_text()
    except OSError:
        return False
    return " avx2" in flags and " fma" in flags


def run_pinned(names, out: Path) -> dict:
    """``collect(names)`` in a fresh process with the pinned environment: the metrics."""
    cmd = [sys.executable, str(Path(__file__).resolve()), "--write", "--golden", str(out), *names]
    done = subprocess.run(cmd, env=pinned_environment(), capture_output=True, text=True)
    if done.returncode:
        raise RuntimeError(f"{' '.join(cmd)} failed ({done.returncode}):\n{done.stdout}{done.stderr}")
    return json.loads(Path(out).read_text())


def _strip(obj):
    if isinstance(obj, dict):
        return {k: _strip(v) for k, v in obj.items() if k not in _CLOCK_KEYS}
    if isinstance(obj, list):
        return [_strip(v) for v in obj]
    return obj


def cases(names=None):
    """(case name, list of single-run scenarios) for every built-in scenario."""
    from lfmujoco.scenario import builtin_scenarios, load_scenario

    out = []
    for name in builtin_scenarios():
        if names and name not in names:
            continue
        base = load_scenario(name)
        variants = base.variants()
        if len(variants) == 1 and base.estimation.enabled:
            variants = [base.replace(seed=s) for s in RANDOM_SEEDS]
        out.append((name, variants))
        if name == "nominal":
            out.append(("nominal-no-payload", [load_scenario(name, {"payload.enabled": False})]))
    return out


def collect(names=None) -> dict:
    """Every case's metrics (clock keys removed), as JSON-ready dicts."""
    from lfmujoco.loop import simulate

    found = {}
    for name, runs in cases(names):
        results = simulate(runs, progress=False, log=None)
        for sc, res in zip(runs, results):
            found[f"{name}|{sc.label}|seed={sc.seed}"] = _strip(res.metrics)
    if not names or "sweep" in names:
        found.update(_sweep())
    return json.loads(json.dumps(found, default=float, allow_nan=True))


def _sweep() -> dict:
    """A small sweep of ``current``: 2 cells x 2 seeds, 60 s each, its cell statistics."""
    from lfmujoco.scenario import load_scenario
    from lfmujoco.sweep import expand_grid, run_sweep

    base = load_scenario("current").replace(duration=60.0)
    with tempfile.TemporaryDirectory() as tmp:
        run_sweep(base, expand_grid(["current_speed=0.1,0.3"], []), 2, Path(tmp), engine="local", jobs=1,
                  progress=False)
        import csv

        with open(Path(tmp) / "cells.csv", newline="") as f:
            rows = list(csv.DictReader(f))
    return {f"sweep|cell {i}": _strip(row) for i, row in enumerate(rows)}


def _first_differences(a, b, path="", limit=5) -> list[str]:
    out: list[str] = []
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(a):
            if k not in b:
                out.append(f"{path}.{k}: missing")
            else:
                out += _first_differences(a[k], b[k], f"{path}.{k}", limit)
            if len(out) >= limit:
                break
    elif isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        for i, (x, y) in enumerate(zip(a, b)):
            out += _first_differences(x, y, f"{path}[{i}]", limit)
            if len(out) >= limit:
                break
    elif json.dumps(a) != json.dumps(b):
        out.append(f"{path}: golden {json.dumps(a)[:60]} new {json.dumps(b)[:60]}")
    return out[:limit]


def compare(found: dict, golden: dict) -> list[str]:
    """One line per case that differs (missing, extra, or any value not bit-identical)."""
    problems = []
    for key in sorted(golden):
        if key not in found:
            problems.append(f"{key}: not run")
        else:
            diff = _first_differences(golden[key], found[key])
            if diff:
                problems.append(f"{key}: " + "; ".join(diff))
    return problems


def assert_unchanged(found: dict, golden: dict) -> None:
    """Raise AssertionError, listing every case that moved or went, unless none did."""
    problems = compare(found, golden)
    assert not problems, "results moved:\n" + "\n".join(problems)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--write", action="store_true", help="record the results instead of comparing with them")
    p.add_argument("--golden", type=Path, default=GOLDEN,
                   help=f"the recorded results to write or compare with (default {GOLDEN.name} beside this script)")
    p.add_argument("cases", nargs="*", help="scenario names to run (default: all, and the sweep)")
    args = p.parse_args(argv)
    found = collect(args.cases or None)
    if args.write:
        args.golden.write_text(json.dumps(found, indent=1, sort_keys=True) + "\n")
        print(f"wrote {len(found)} cases to {args.golden}")
        return 0
    golden = json.loads(args.golden.read_text())
    if args.cases:
        wanted = set(args.cases) | {f"{c}-no-payload" for c in args.cases}
        golden = {k: v for k, v in golden.items() if k.split("|")[0] in wanted}
    problems = compare(found, golden)
    for line in problems:
        print(line)
    new = sorted(set(found) - set(golden))
    for key in new:
        print(f"{key}: new (not in {args.golden.name}; not compared)")
    print(f"{len(problems)} of {len(golden)} recorded cases differ" if problems
          else f"all {len(golden)} recorded cases bit-identical" + (f"; {len(new)} new" if new else ""))
    return 1 if problems else 0


if __name__ == "__main__":
    if "numpy" not in sys.modules:  # before anything imports it
        os.environ.update(pinned_environment())
    sys.exit(main())
