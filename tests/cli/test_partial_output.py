"""Where an unfinished run's output goes, as docs/outputs.md says (issue 25, defect 3)."""

import json
from pathlib import Path

from lfmujoco.outputs import MANIFEST, Staging

DOCS = Path(__file__).resolve().parents[2] / "docs" / "outputs.md"


def _stage(dest: Path, text: str) -> Staging:
    stage = Staging(dest)
    (stage.path / "metrics.json").write_text(text)
    return stage


def _partial(folder: Path) -> bool:
    return (folder / "PARTIAL").is_file() and json.loads((folder / MANIFEST).read_text())["partial"] is True


def test_an_unfinished_run_into_a_new_or_empty_out_goes_into_out_itself(tmp_path):
    assert _stage(tmp_path / "new", "1").keep_partial() == tmp_path / "new"
    (tmp_path / "empty").mkdir()
    assert _stage(tmp_path / "empty", "2").keep_partial() == tmp_path / "empty"
    assert _partial(tmp_path / "new") and _partial(tmp_path / "empty")
    assert not list(tmp_path.glob("*.partial*")) and not list(tmp_path.glob(".*.tmp"))


def test_an_unfinished_run_over_an_earlier_one_goes_beside_it_and_replaces_an_earlier_partial(tmp_path):
    out = tmp_path / "run"
    _stage(out, "finished").commit()
    assert _stage(out, "first try").keep_partial() == tmp_path / "run.partial"
    assert _stage(out, "second try").keep_partial() == tmp_path / "run.partial"  # lfmujoco's own: replaced
    assert (out / "metrics.json").read_text() == "finished" and not (out / "PARTIAL").exists()
    assert (tmp_path / "run.partial" / "metrics.json").read_text() == "second try"
    assert _partial(tmp_path / "run.partial")


def test_an_unfinished_run_keeps_files_it_did_not_write_in_out_partial(tmp_path):
    out = tmp_path / "run"
    _stage(out, "finished").commit()
    (tmp_path / "run.partial").mkdir()
    (tmp_path / "run.partial" / "notes.txt").write_text("mine")
    where = _stage(out, "try").keep_partial()
    assert where.parent == tmp_path and where.name.startswith("run.partial-")
    assert (tmp_path / "run.partial" / "notes.txt").read_text() == "mine"
    assert (where / "metrics.json").read_text() == "try" and _partial(where)


def test_the_docs_say_what_the_behaviour_is():
    text = " ".join(DOCS.read_text().split())
    assert "`<out>` new or empty: into `<out>` itself" in text
    assert "this one goes to `<out>.partial/`, replacing an earlier partial output there" in text
    assert "a new `<out>.partial-XXXXXXXX/` beside it" in text
    assert "writes what it logged to `<out>.partial/`" not in text  # the old, wrong sentence
