"""The deliberate-bug list stays applicable: every snippet is in its file exactly once and
every selection names existing test files (a merge that rewrites a line shows up here, in
`make test`, rather than as a broken `make mutants` run)."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.mutants.run import ROOT, check_snippet, load

MUTANTS = load()


def test_the_list_covers_the_required_bugs() -> None:
    assert len(MUTANTS) >= 10
    assert len({m.name for m in MUTANTS}) == len(MUTANTS)


@pytest.mark.parametrize("mutant", MUTANTS, ids=lambda m: m.name)
def test_mutant_applies(mutant) -> None:
    path = ROOT / mutant.file
    assert path.is_file(), mutant.file
    assert check_snippet(mutant, path.read_text()) is None
    files = [t.split("::")[0] for t in mutant.tests if t.startswith("tests/")]
    assert files, "a mutant must name the test files that catch it"
    for name in files:
        assert (ROOT / name).exists(), name
    assert Path(mutant.file).parts[0] != "tests", "mutate the code, not the tests"


def test_a_surviving_mutant_fails_the_run(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    """The runner itself: a mutant its tests cannot see is reported MISSED, exit status 1."""
    from tests.mutants.run import main

    listing = tmp_path / "list.toml"
    listing.write_text(
        "[[mutant]]\n"
        'name = "invisible"\n'
        'file = "README.md"\n'
        'original = "# cubeprobe\\n"\n'
        'replacement = "# cubeprobe!\\n"\n'
        'tests = ["tests/test_mutants_list.py::test_the_list_covers_the_required_bugs"]\n'
    )
    assert main(["--file", str(listing)]) == 1
    out = capsys.readouterr().out
    assert "MISSED   invisible" in out and "0 of 1 mutants caught" in out
