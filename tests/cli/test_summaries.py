"""The shared aggregate and verdict of lfmujoco.summaries, against values worked by hand."""

import math

from lfmujoco.summaries import aggregate, all_requirements_met


def test_aggregate_is_the_sample_statistics_of_the_values_present():
    agg = aggregate([1.0, None, 3.0, float("nan"), 5.0])  # None and NaN: runs without the value
    assert agg["mean"] == 3.0
    assert agg["std"] == 2.0  # sqrt(((1-3)^2 + 0 + (5-3)^2) / (3 - 1))
    assert (agg["worst"], agg["best"]) == (5.0, 1.0)


def test_aggregate_worst_is_the_minimum_where_less_is_worse():
    agg = aggregate([0.4, 0.1, 0.3], worst="min")  # a clearance
    assert (agg["worst"], agg["best"]) == (0.1, 0.4)
    assert math.isclose(agg["mean"], 0.8 / 3, rel_tol=1e-15)


def test_aggregate_of_one_value_has_no_spread_and_of_none_is_empty():
    assert aggregate([2.5])["std"] == 0.0
    assert aggregate([None, float("nan")]) == {"mean": None, "std": None, "worst": None, "best": None}


def test_a_requirement_not_judged_counts_as_met_and_a_failed_one_does_not():
    assert all_requirements_met({"requirements": {"thrust": True, "station_keeping": None}})
    assert not all_requirements_met({"requirements": {"thrust": True, "leader_rmse": False}})


# -- the Monte Carlo table, from the metrics groups' declarations -----------------------------
def _run(seed, x, followers=("f1", "f2"), payload=True):
    """A run's metrics.json with only what the Monte Carlo reads (x: the leader's RMSE x)."""
    def follower(i, name):
        return {"name": name, "rmse_m": {"x": 0.1 * (i + 1), "y": 0.2}, "velocity_rmse_mps": {"u": 0.0, "v": 0.0},
                "station_keeping": {"max_error_m": 0.3 + i, "max_heading_error_deg": 1.0 + i}}
    m = {"scenario": "nominal", "seed": seed, "status": "completed",
         "leader": {"rmse_m": {"x": x, "y": 2.0}, "heading_error_rms_deg": 0.5},
         "followers": [follower(i, n) for i, n in enumerate(followers)],
         "requirements": {"leader_rmse": True}}
    if payload:
        m["payload"] = {"stable": True, "max_tension_N": 100.0 + seed, "max_tilt_deg": 3.0}
    return m


def _table(stats):
    from types import SimpleNamespace

    from lfmujoco.summaries import monte_carlo_markdown

    text = monte_carlo_markdown(stats, SimpleNamespace(name="nominal"))
    return [line for line in text.splitlines() if line.count("|") == 5 and " ± " in line and "quantity" not in line]


def test_the_monte_carlo_rows_are_the_groups_declared_rows_in_their_order():
    from lfmujoco.summaries import monte_carlo_summary

    stats = monte_carlo_summary([_run(0, 1.0), _run(1, 3.0)])
    assert [r.split(" | ")[0][2:] for r in _table(stats)] == [
        "leader RMSE x (m)", "leader RMSE y (m)",
        "f1 RMSE x (m)", "f1 RMSE y (m)", "f1 station error after settling (m)",
        "f1 heading error after settling (deg)",
        "f2 RMSE x (m)", "f2 RMSE y (m)", "f2 station error after settling (m)",
        "f2 heading error after settling (deg)",
        "leader heading error RMS (deg)", "payload peak tension (N)", "payload peak tilt (deg)"]
    # mean ± sample std, worst, and Table 7's value beside the leader's RMSE x
    assert _table(stats)[0] == "| leader RMSE x (m) | 2.00 ± 1.41 | 3.00 | 2.18 |"
    assert _table(stats)[4] == "| f1 station error after settling (m) | 0.30 ± 0.00 | 0.30 |  |"


def test_a_group_that_does_not_apply_gives_no_monte_carlo_rows():
    from lfmujoco.summaries import monte_carlo_summary

    rows = _table(monte_carlo_summary([_run(0, 1.0, followers=(), payload=False)]))
    assert [r.split(" | ")[0][2:] for r in rows] == ["leader RMSE x (m)", "leader RMSE y (m)",
                                                      "leader heading error RMS (deg)"]


def test_a_row_declared_in_a_group_reaches_the_monte_carlo_page(monkeypatch):
    from lfmujoco.metrics.group import SummaryRow
    from lfmujoco.metrics.payload import Payload
    from lfmujoco.summaries import monte_carlo_summary

    new = SummaryRow("payload depth (m)", "payload.max_depth_m", (50, 2))
    monkeypatch.setattr(Payload, "summary_rows", (*Payload.summary_rows, new))
    runs = [_run(0, 1.0), _run(1, 1.0)]
    for m, depth in zip(runs, (10.0, 14.0)):
        m["payload"]["max_depth_m"] = depth
    assert _table(monte_carlo_summary(runs))[-1] == "| payload depth (m) | 12.00 ± 2.83 | 14.00 |  |"


# -- the payload's verdict in words (docs/payload.md, "The verdict: stable, rigging_ok, safe") ------
def _verdict(stable=True, reasons=(), rigging=(), **extra):
    """Payload metrics with what the verdict's text reads; two cables of WLL 4520 N."""
    rigging = list(rigging)
    p = {"stable": stable, "reasons": list(reasons), "rigging_ok": not rigging, "rigging_reasons": rigging,
         "safe": stable and not rigging, "max_daf": 1.5, "snaps": 0, "rigging_limits": {"max_daf": 2.0, "max_snaps": 0},
         "cables": [{"hull": "leader", "peak_N": 300.0, "wll_N": 4520.0},
                    {"hull": "follower", "peak_N": 200.0, "wll_N": 4520.0}]}
    p.update(extra)
    return p


def test_the_payload_is_called_safe_only_when_its_ride_and_its_rigging_both_hold():
    from lfmujoco.summaries import payload_verdict_text

    assert payload_verdict_text(_verdict()) == "payload safe"
    # issue 34's main job: a stable ride on slings that go slack and snap
    assert payload_verdict_text(_verdict(rigging=["slack_sling", "daf", "snaps"], max_daf=19.2, snaps=1071)) == \
        "payload NOT safe: rigging (slack_sling, daf 19.2 > 2, snaps 1071 > 0); ride stable"
    assert payload_verdict_text(_verdict(stable=False, reasons=["tilt", "cable_angle"])) == \
        "payload NOT safe: ride NOT stable (tilt, cable_angle); rigging ok"
    assert payload_verdict_text(_verdict(stable=False, reasons=["tilt"], rigging=["snaps"], snaps=3)) == \
        "payload NOT safe: rigging (snaps 3 > 0); ride NOT stable (tilt)"
    # the WLL names the cable nearest its limit, with both numbers
    over = _verdict(rigging=["wll"], cables=[{"hull": "leader", "peak_N": 5000.0, "wll_N": 4520.0},
                                             {"hull": "follower", "peak_N": 4600.0, "wll_N": 4520.0}])
    assert payload_verdict_text(over) == \
        "payload NOT safe: rigging (wll 5000 N > 4520 N (cable to leader)); ride stable"
    # the limits are the run's own
    wide = _verdict(rigging=["daf"], max_daf=3.2, rigging_limits={"max_daf": 2.5, "max_snaps": 4})
    assert payload_verdict_text(wide) == "payload NOT safe: rigging (daf 3.2 > 2.5); ride stable"


def test_a_run_with_nothing_to_judge_is_not_safe_and_old_metrics_say_what_was_not_judged():
    from lfmujoco.summaries import payload_verdict_text

    gone = _verdict(stable=False, reasons=["diverged"], rigging=["diverged"])
    assert payload_verdict_text(gone) == "payload NOT safe: the run diverged"
    none = _verdict(stable=False, reasons=["no_samples"], rigging=["no_samples"])
    assert payload_verdict_text(none) == "payload NOT safe: no samples"
    # a metrics.json written before the rigging verdict: its ride's verdict, never "stable" alone
    assert payload_verdict_text({"stable": True, "reasons": []}) == "payload stable (rigging not judged)"


def test_no_verdict_of_a_failed_rig_reads_stable_alone():
    import itertools

    from lfmujoco.summaries import payload_verdict_text

    for n in range(1, 5):
        for rig in itertools.combinations(["slack_sling", "wll", "daf", "snaps"], n):
            for stable in (True, False):
                text = payload_verdict_text(_verdict(stable=stable, reasons=[] if stable else ["tilt"], rigging=rig,
                                                     max_daf=3.0, snaps=2))
                assert text.startswith("payload NOT safe: rigging (") and "safe" not in text.replace("NOT safe", "")
                assert all(r in text for r in rig), text


def test_the_monte_carlo_counts_the_safe_the_stable_and_the_sound_rigs():
    from lfmujoco.summaries import monte_carlo_markdown, monte_carlo_summary
    from types import SimpleNamespace

    runs = [_run(s, 1.0) for s in range(4)]
    for m, (stable, rig) in zip(runs, [(True, True), (True, False), (True, False), (False, True)]):
        m["payload"].update(stable=stable, rigging_ok=rig, safe=stable and rig)
    stats = monte_carlo_summary(runs)
    assert (stats["payload_safe_fraction"], stats["payload_stable_fraction"],
            stats["payload_rigging_ok_fraction"]) == (0.25, 0.75, 0.5)
    text = monte_carlo_markdown(stats, SimpleNamespace(name="nominal"))
    assert "| payload safe (stable and rigging ok) | 25% |" in text
    assert "| payload stable (the ride) | 75% |" in text and "| payload rigging ok | 50% |" in text
    # runs written before the rigging verdict: no safe fraction is made up
    assert "payload_safe_fraction" not in monte_carlo_summary([_run(0, 1.0)])


def test_the_sweep_cells_table_shows_safe_stable_and_rigging_pass_rates():
    from lfmujoco.summaries import cells_markdown

    row = {"cell": 0, "grid.k": 1.0, "runs": 4, "completed": 4, "pass.all_requirements": 1.0,
           "pass.payload_safe": 0.25, "pass.payload_stable": 1.0, "pass.payload_rigging_ok": 0.25}
    lines = cells_markdown([row], partial=False).splitlines()
    head = [c.strip() for c in lines[2].strip("|").split("|")]
    cells = [c.strip() for c in lines[4].strip("|").split("|")]
    got = dict(zip(head, cells))
    assert (got["payload safe"], got["payload stable"], got["rigging ok"]) == ("25%", "100%", "25%")


# -- real runs: the default rig and a taut one, through summary.md and the CLI ------------------------
def test_summary_md_has_the_safe_and_rigging_columns_of_a_real_run():
    from conftest import run_scenario
    from lfmujoco.summaries import summary_markdown

    result, m = run_scenario("current", duration=20.0)
    text = summary_markdown([m], result.scenario)
    lines = text.splitlines()
    at = next(i for i, line in enumerate(lines) if "| payload safe |" in line)  # the requirements table
    head, row = ([c.strip() for c in lines[i].strip("|").split("|")] for i in (at, at + 2))
    got = dict(zip(head, row))
    p = m["payload"]
    assert got["payload safe"] == "NO" and got["payload stable (the ride)"] == "yes"
    assert got["rigging ok"] == (f"NO: slack_sling, daf {p['max_daf']:.1f} > 2, snaps {p['snaps']} > 0")
    assert "at most 2 and at most 0 snaps" in text


def test_the_cli_says_the_default_rig_is_not_safe_and_exits_0(tmp_path, capsys):
    from lfmujoco.run import main

    out = tmp_path / "current"
    assert main(["--scenario", "current", "--duration", "20", "--no-video", "--no-figures", "--out", str(out)]) == 0
    line = next(x for x in capsys.readouterr().out.splitlines() if x.startswith("payload "))
    assert line.startswith("payload NOT safe: rigging (slack_sling, daf ") and "snaps " in line
    assert "; ride stable; max tilt" in line
    import json

    p = json.loads((out / "metrics.json").read_text())["payload"]
    assert (p["safe"], p["stable"], p["rigging_ok"]) == (False, True, False)


def test_the_cli_says_a_taut_rig_is_safe(tmp_path, capsys):
    from lfmujoco.run import main

    out = tmp_path / "heavy"
    assert main(["--scenario", "nominal", "--duration", "30", "--set", "payload.net_buoyancy_fraction=-0.3",
                 "--no-video", "--no-figures", "--out", str(out)]) == 0
    line = next(x for x in capsys.readouterr().out.splitlines() if x.startswith("payload "))
    assert line.startswith("payload safe; max tilt"), line
