"""Every sub-command's ``--help`` says what it does, with an example, and tells the true defaults."""

import re

import pytest

from app.cli import COMMAND_MODULES, build_parser, main


def command_names() -> list[str]:
    return [name.rstrip("_") for name in COMMAND_MODULES]


@pytest.mark.parametrize("name", command_names())
def test_sub_command_help_has_a_description_and_a_runnable_example(name, capsys):
    with pytest.raises(SystemExit) as stop:
        main([name, "--help"])
    assert stop.value.code == 0
    text = capsys.readouterr().out
    description = text.split("\n\n")[1]
    assert len(description.split()) >= 10 and not description.startswith(("positional", "options"))
    examples = re.findall(r"^  (musclebench\b.*)$", text, flags=re.M)
    assert examples, text
    parser = build_parser()
    for line in examples:
        argv = line.split()[1:]
        args = parser.parse_args(argv if argv else ["gui"])  # an example parses as written
        assert args.command == (name if argv else "gui")


def test_reconstruct_help_tells_the_defaults_the_code_uses(capsys):
    from pipeline.surface.reconstruct import ReconstructParams

    with pytest.raises(SystemExit):
        main(["reconstruct", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    used = ReconstructParams.from_options()
    assert f"surface method (default: {used.surface.method})" in text
    assert f"smoothing (default: {used.smoothing.method})" in text
    assert f"decimation (default: {used.low.method})" in text
    assert f"tolerance (default {used.low.tolerance_mm:g})" in text
    assert "flying-edges)" not in text and "thesis patch fit)" not in text
