"""The README's Python examples run as written, and its commands name real options."""

import re
from pathlib import Path

import pytest

README = (Path(__file__).resolve().parents[2] / "README.md").read_text()
BLOCKS = re.findall(r"```python\n(.*?)```", README, flags=re.S)


def test_the_readme_has_python_examples():
    assert len(BLOCKS) >= 3


@pytest.mark.slow
@pytest.mark.parametrize("index", range(len(BLOCKS)))
def test_each_python_example_runs(index, capsys):
    pytest.importorskip("gymnasium")
    exec(compile(BLOCKS[index], f"README.md python block {index}", "exec"), {})
    assert capsys.readouterr().out.strip()  # each example prints what it shows


def test_every_option_the_readme_names_exists():
    from lfmujoco.run import build_parser

    known = {s for a in build_parser()._actions for s in a.option_strings}
    named = set(re.findall(r"`(--[a-z-]+)", README))
    sweep_only = {"--grid", "--zip", "--engine", "--address", "--heatmap", "--chunk"}
    assert named - sweep_only <= known, named - sweep_only - known


def test_the_readme_s_scenario_file_is_valid():
    import tomllib

    from lfmujoco.scenario import parse_scenario
    from lfmujoco.team import team_geometry

    (block,) = re.findall(r"```toml\n(.*?)```", README, flags=re.S)
    sc = parse_scenario(tomllib.loads(block), source="README.md")
    assert sc.name == "my_mission" and team_geometry(sc).n_hulls == 3
