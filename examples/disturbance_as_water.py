"""The paper's pose disturbance read three ways, over the same seeds of a mission: the table
of docs/estimation.md ("The pose disturbance as moving water"), printed as Markdown.

    python examples/disturbance_as_water.py                       # current, 20 seeds, jump / water / kick
    python examples/disturbance_as_water.py --seeds 4 --duration 60 --kinds jump water

Each kind is ``estimation.pose_disturbance`` ("jump", the default; "water"; "kick") on the
built-in scenario as it is, every other key unchanged ("none": the pose part of w set to zero
in ``estimation.disturbance_std``, its velocity part kept, the reference); the seeds of one kind run as one batch
(the same w and v draws in every kind: the disturbance and the noise come from the seed). A
figure is the mean over the seeds (the worst where it says so).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from lfmujoco.loop import simulate
from lfmujoco.scenario import load_scenario

KINDS = ("jump", "water", "kick", "none")
#: kind -> scenario overrides; "none", the reference: no pose part of w at all (its velocity part kept)
OVERRIDES = {k: {"estimation.pose_disturbance": k} for k in KINDS[:3]}
OVERRIDES["none"] = {"estimation.disturbance_std": [0.0, 0.0, 0.0, 0.01, 0.01, 0.01]}


def fly(mission: str, kind: str, n_seeds: int, duration: float | None, nthread: int) -> dict:
    """Run ``n_seeds`` seeds of ``mission`` with the pose disturbance ``kind``; the table's figures."""
    base = load_scenario(mission, OVERRIDES[kind])
    if duration is not None:
        base = base.replace(duration=duration)
    t0 = time.perf_counter()
    runs = simulate([base.replace(seed=base.seed + s, label=f"seed {base.seed + s}") for s in range(n_seeds)],
                    progress=False, log=None, nthread=nthread)
    wall = time.perf_counter() - t0
    ms = [r.metrics for r in runs]
    fol = [f for m in ms for f in m["followers"]]

    def mean(values):
        return float(np.mean(values))

    cables = [m["payload"]["cables"] for m in ms]
    return {
        "mission": mission, "kind": kind, "seeds": n_seeds, "duration_s": base.duration, "wall_s": wall,
        "completed": sum(r.status == "completed" for r in runs),
        # the leader's KF error: its estimate's position RMSE against the truth (metrics leader.estimate)
        "kf_error": [mean([m["leader"]["estimate"]["position_rmse_m"][a] for m in ms]) for a in "xy"],
        "kf_heading_deg": mean([m["leader"]["estimate"]["heading_rmse_deg"] for m in ms]),
        "leader_rmse": [mean([m["leader"]["rmse_m"][a] for m in ms]) for a in "xy"],
        "leader_rmse_std": [float(np.std([m["leader"]["rmse_m"][a] for m in ms])) for a in "xy"],
        "follower_rmse": [mean([f["rmse_m"][a] for f in fol]) for a in "xy"],
        "follower_rate": mean([f["thrust_rate_rms_N_per_s"]["horizontal_mean"] for f in fol]),
        "leader_rate": mean([m["leader"]["thrust_rate_rms_N_per_s"]["horizontal_mean"] for m in ms]),
        # slack time: each cable's fraction of the run spent slack (leader's cable first)
        "slack_fraction": [mean([c[i]["slack_fraction"] for c in cables]) for i in range(len(cables[0]))],
        "longest_slack_s": max(max(c["longest_slack_s"] for c in cs) for cs in cables),
        "snaps": mean([m["payload"]["snaps"] for m in ms]),
        "daf": mean([m["payload"]["max_daf"] for m in ms]),
        "peak_tension_N": mean([m["payload"]["max_tension_N"] for m in ms]),
    }


HEADER = ("| pose disturbance | seeds | leader KF error x / y m | leader RMSE x / y m | follower RMSE x / y m "
          "| follower thrust-rate RMS N/s | leader thrust-rate RMS N/s | slack time, leader's / follower's cable "
          "| longest slack s (worst) | snaps per run | max DAF | peak tension N |\n" + "|---" * 12 + "|")


def row(d: dict) -> str:
    s = d["slack_fraction"]
    return (f"| `{d['kind']}` | {d['completed']}/{d['seeds']} | {d['kf_error'][0]:.3f} / {d['kf_error'][1]:.3f} "
            f"| {d['leader_rmse'][0]:.3f} / {d['leader_rmse'][1]:.3f} | {d['follower_rmse'][0]:.3f} / "
            f"{d['follower_rmse'][1]:.3f} | {d['follower_rate']:.0f} | {d['leader_rate']:.0f} "
            f"| {100 * s[0]:.1f} % / {100 * s[-1]:.1f} % | {d['longest_slack_s']:.2f} | {d['snaps']:.0f} "
            f"| {d['daf']:.2f} | {d['peak_tension_N']:.0f} |")


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--mission", default="current", help="built-in scenario (default current)")
    p.add_argument("--kinds", nargs="+", choices=KINDS, default=list(KINDS[:3]),
                   help="default jump water kick; 'none' (no pose part of w) is the reference")
    p.add_argument("--seeds", type=int, default=20, help="seeds per kind (default 20)")
    p.add_argument("--duration", type=float, help="s, instead of the scenario's own")
    p.add_argument("--nthread", type=int, default=1, help="threads stepping each batch (default 1)")
    p.add_argument("--json", help="also write the figures to this JSON file")
    args = p.parse_args(argv)
    if args.seeds < 1:
        p.error(f"--seeds must be >= 1, got {args.seeds}")
    rows = []
    print(HEADER, flush=True)
    for kind in args.kinds:
        d = fly(args.mission, kind, args.seeds, args.duration, args.nthread)
        rows.append(d)
        print(row(d), f"<!-- {d['wall_s']:.0f} s -->", flush=True)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1)


if __name__ == "__main__":
    main()
