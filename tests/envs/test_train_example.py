"""Smoke test of examples/train_ppo.py: a few hundred PPO steps run and write their curve
(needs the [train] extra; skipped without it)."""

import csv
import importlib.util
import json
from pathlib import Path

import pytest

pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")


def test_train_ppo_runs_a_few_hundred_steps_and_writes_its_curve(tmp_path):
    spec = importlib.util.spec_from_file_location("train_ppo", Path(__file__).parents[2] / "examples/train_ppo.py")
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    summary = example.main(["--timesteps", "256", "--num-envs", "2", "--n-steps", "64", "--eval-every", "128",
                            "--duration", "3", "--out", str(tmp_path)])
    rows = list(csv.DictReader((tmp_path / "learning_curve.csv").open()))
    assert [int(r["steps"]) for r in rows] == [0, 128, 256]
    assert json.loads((tmp_path / "summary.json").read_text())["timesteps"] == summary["timesteps"] == 256
    assert (tmp_path / "learning_curve.png").stat().st_size > 1000
    # the PID holds station far better than random actions on the same episode
    assert summary["PID"]["station_error_m"] < summary["random"]["station_error_m"]
