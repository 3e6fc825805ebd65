"""The fuzz suite: every reader and every CLI command on generated and
hand-made bad input (:mod:`app.bench.fuzz`); every input must end in a
result or a clean error, never a traceback, a hang or NaN in JSON."""

from __future__ import annotations

import pytest

from app.bench import fuzz

# the fuzz cases take seconds together; they run in `make test`, not `make test-fast`
pytestmark = pytest.mark.slow


def _check(tally: fuzz.Tally) -> None:
    print(tally.line())
    assert tally.tried > 0
    assert tally.tracebacks == [], fuzz.report([tally])
    assert tally.hangs == [], fuzz.report([tally])
    assert tally.invalid_json == 0


def test_points_reader_and_info(tmp_path):
    tally = fuzz.points_case(tmp_path, 25)
    _check(tally)
    assert tally.clean >= tally.tried // 2  # the mutations mostly break the file


def test_study_json(tmp_path):
    _check(fuzz.study_case(tmp_path, 25))


def test_outline_files(tmp_path):
    _check(fuzz.outlines_case(tmp_path, 25))


def test_images_and_import(tmp_path):
    tally = fuzz.images_case(tmp_path, 12)
    _check(tally)
    # a failed import leaves nothing behind
    assert not [
        p.name
        for p in tmp_path.iterdir()
        if p.name.startswith(".img-out") or p.name.startswith("img-out") and not (p / "study.json").is_file()
    ]


def test_phantom_truth(tmp_path, small_phantom):
    tally = fuzz.truth_case(tmp_path, small_phantom.root)
    _check(tally)
    assert tally.clean == tally.tried


@pytest.mark.parametrize("examples", [30])
def test_cli_arguments(tmp_path, examples):
    _check(fuzz.cli_case(tmp_path, examples))
