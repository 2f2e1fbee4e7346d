"""Does each cable's peak tension converge with the physics timestep? (docs/payload.md)

Runs each scenario at its timestep and at a quarter of it (or at the divisors given), for
seeds 0 to --seeds - 1, and prints each cable's peak tension, slack fraction and snap
count at each, with the peak's relative change from one step to the next.

    python examples/rope_convergence.py current team3 chain3 --seeds 3
    python examples/rope_convergence.py current team3 --seeds 1 --divisors 1 4 16 --perturb
    python examples/rope_convergence.py current --fixes

``--perturb`` also runs the second step with the sea current x 1.0005: a change no
timestep can be blamed for. ``--fixes`` prints, instead, the slack-sling verdict of seed 0
under the fixes of docs/payload.md (heavier payloads, a softer rope, longer cables, slower
segments).
"""

from __future__ import annotations

import argparse

from lfmujoco.loop import simulate
from lfmujoco.scenario import load_scenario

#: (label, overrides) of docs/payload.md's fixes table
FIXES = [
    ("as built", {}),
    ("the pose disturbance as a kick", {"estimation.pose_disturbance": "kick"}),
    ("10 % heavy", {"payload.net_buoyancy_fraction": -0.1}),
    ("20 % heavy", {"payload.net_buoyancy_fraction": -0.2}),
    ("30 % heavy", {"payload.net_buoyancy_fraction": -0.3}),
    ("soft rope EA 45 kN", {"cables.EA_N": 45200.0}),
    ("10 % heavy, EA 45 kN", {"payload.net_buoyancy_fraction": -0.1, "cables.EA_N": 45200.0}),
    ("30 % heavy, EA 45 kN", {"payload.net_buoyancy_fraction": -0.3, "cables.EA_N": 45200.0}),
    ("4 m cables", {"payload.cable_length": 4.0}),
    ("segments 100 s (350 s run)", {"trajectory.segment_times": [100.0, 100.0, 100.0], "duration": 350.0}),
]


def metrics(sc):
    return simulate([sc], progress=False, log=None)[0].metrics


def convergence(names, seeds, divisors, over, perturb) -> None:
    steps = " | ".join(f"peak at dt/{d} (N)" if d > 1 else "peak at dt (N)" for d in divisors)
    changes = " | ".join(f"dt/{a} vs dt/{b}" if a > 1 else f"dt vs dt/{b}" for a, b in zip(divisors, divisors[1:]))
    extra = " | perturbed (N) | vs perturbed" if perturb else ""
    print(f"| scenario | seed | cable | {steps} | {changes} | slack at each | snaps at each{extra} |")
    print("|---" * (5 + 2 * len(divisors) - 1 + (2 if perturb else 0)) + "|")
    for name in names:
        for seed in range(seeds):
            sc = load_scenario(name, over).replace(seed=seed)
            runs = [metrics(sc.replace(timestep=sc.timestep / d))["payload"]["cables"] for d in divisors]
            if perturb:
                cur = list(sc.current)
                cur[0] *= 1.0005
                pert = metrics(sc.replace(timestep=sc.timestep / divisors[1], current=cur))["payload"]["cables"]
            for i, c in enumerate(runs[0]):
                peaks = [r[i]["peak_N"] for r in runs]
                row = [name, str(seed), c["hull"], *(f"{p:.0f}" for p in peaks),
                       *(f"{a / b - 1:+.1%}" for a, b in zip(peaks, peaks[1:])),
                       ", ".join(f"{r[i]['slack_fraction']:.1%}" for r in runs),
                       ", ".join(str(r[i]["snaps"]) for r in runs)]
                if perturb:
                    row += [f"{pert[i]['peak_N']:.0f}", f"{peaks[1] / pert[i]['peak_N'] - 1:+.1%}"]
                print("| " + " | ".join(row) + " |", flush=True)


def fixes(names, over) -> None:
    print("| scenario | variant | slack-sling utilisation (worst) | met | stable | peak per cable (N) | DAF | slack time "
          "| snaps | max tilt (deg) | leader RMSE x, y (m) | requirements |")
    print("|---" * 12 + "|")
    for name in names:
        for label, fix in FIXES:
            m = metrics(load_scenario(name, {**over, **fix}))
            p, c = m["payload"], m["payload"]["cables"]
            ss = p["slack_sling"]
            failed = [k for k, ok in m["requirements"].items() if not ok]
            row = [name, label, f"{ss['worst']:.2f}", "yes" if ss["ok"] else "no",
                   "yes" if p["stable"] else "no: " + ", ".join(p["reasons"]),
                   ", ".join(f"{x['peak_N']:.0f}" for x in c), ", ".join(f"{x['daf']:.1f}" for x in c),
                   ", ".join(f"{100 * x['slack_fraction']:.0f} %" for x in c), ", ".join(str(x["snaps"]) for x in c),
                   f"{p['max_tilt_deg']:.1f}", f"{m['leader']['rmse_m']['x']:.2f}, {m['leader']['rmse_m']['y']:.2f}",
                   "all met" if not failed else "fails " + ", ".join(failed)]
            print("| " + " | ".join(row) + " |", flush=True)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenarios", nargs="+")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--divisors", type=int, nargs="+", default=[1, 4],
                    help="timestep divisors, ascending, starting with 1 (default: 1 4)")
    ap.add_argument("--set", action="append", default=[], help="KEY=VALUE override (TOML value)")
    ap.add_argument("--perturb", action="store_true", help="also the second step with the current x 1.0005")
    ap.add_argument("--fixes", action="store_true", help="the slack-sling verdict under docs/payload.md's fixes")
    args = ap.parse_args(argv)
    import tomllib

    over = {k: tomllib.loads(f"v = {v}")["v"] for k, v in (s.split("=", 1) for s in args.set)}
    if args.fixes:
        fixes(args.scenarios, over)
        return
    if len(args.divisors) < 2 or args.divisors[0] != 1 or sorted(args.divisors) != args.divisors:
        ap.error("--divisors: at least two, ascending, the first 1")
    convergence(args.scenarios, args.seeds, args.divisors, over, args.perturb)


if __name__ == "__main__":
    main()
