"""The layout of tests/ (docs/testing.md, "Folders"): every test file in the folder of the
package it tests, and no two with the same name (the files are imported by their names)."""

from pathlib import Path

TESTS = Path(__file__).resolve().parents[1]


def test_every_test_file_sits_in_a_folder_and_no_two_share_a_name():
    files = sorted(p for p in TESTS.rglob("test_*.py") if "__pycache__" not in p.parts)
    flat = [p.name for p in files if p.parent == TESTS]
    assert not flat, f"test files directly under tests/: {flat} (put each in the folder of its package)"
    names = [p.name for p in files]
    twice = sorted({n for n in names if names.count(n) > 1})
    assert not twice, f"test files sharing a name (pytest imports them by their name): {twice}"
    assert not list(TESTS.rglob("__init__.py")), "tests/ holds no packages (docs/testing.md says why)"
