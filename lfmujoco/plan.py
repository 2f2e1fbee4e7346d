"""Command line: the lift plan of a scenario, without simulating (docs/payload.md, "The lift plan").

    python -m lfmujoco.plan --scenario current
    lfmujoco plan --scenario team3 --set payload.net_buoyancy_fraction=-0.1
    python -m lfmujoco.plan --scenario current --json       # the metrics.json "rigging" object

A scenario of several runs (``[[variant]]``) gets one plan per variant (``--variant LABEL``: one).
Exit codes: 0 done; 2 bad input, or a scenario without a payload (nothing to lift).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from lfmujoco.cli import EXIT_USAGE, assignment
from lfmujoco.geometry import TeamError
from lfmujoco.metrics import to_json
from lfmujoco.rigging import lift_plan
from lfmujoco.scenario import ScenarioError, load_scenario

__all__ = ["main", "build_parser"]


def _prog() -> str:
    """``lfmujoco plan`` under the console script, else ``python -m lfmujoco.plan``."""
    return "lfmujoco plan" if Path(sys.argv[0]).name == "lfmujoco" else "python -m lfmujoco.plan"


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=_prog(), description="The lift plan of an lfmujoco scenario with a payload: "
                                "static loads, WLL, periods, the snap load and whether the cables go slack.")
    p.add_argument("--scenario", required=True, metavar="NAME|FILE.toml",
                   help="built-in name (python -m lfmujoco.run --list) or a TOML file")
    p.add_argument("--set", type=assignment, action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario key, e.g. --set cables.material=nylon (repeatable)")
    p.add_argument("--variant", help="only this variant of a multi-run scenario")
    p.add_argument("--json", action="store_true", help="print the plan as JSON (metrics.json's 'rigging')")
    return p


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        base = load_scenario(args.scenario, dict(args.set))
        variants = base.variants()
        if args.variant is not None:
            variants = [v for v in variants if v.label == args.variant]
            if not variants:
                parser.error(f"--variant {args.variant!r} is not one of {[v.label for v in base.variants()]}")
        if not base.payload.enabled and all(not v.payload.enabled for v in variants):
            print(f"{parser.prog}: error: scenario {base.name!r} has no payload (payload.enabled = false): there is "
                  f"no lift to plan", file=sys.stderr)
            return EXIT_USAGE
        plans = [(v, lift_plan(v)) for v in variants if v.payload.enabled]
    except (ScenarioError, TeamError, ValueError) as exc:
        print(f"{parser.prog}: error: {str(exc).splitlines()[0]}", file=sys.stderr)
        return EXIT_USAGE
    if args.json:
        out = [p.as_dict() for _, p in plans]
        print(to_json(out[0] if len(out) == 1 else out, indent=2))
        return 0
    for i, (v, p) in enumerate(plans):
        if len(plans) > 1:
            print(("\n" if i else "") + f"[{v.label}]")
        print("\n".join(p.lines()))
        if p.notes:
            print("\n".join(f"  note: {n}" for n in p.notes))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
