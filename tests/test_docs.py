"""The generated docs stay current with the code they describe."""

from pathlib import Path

from vfc import config

ROOT = Path(__file__).resolve().parents[1]


def test_parameters_doc_is_current():
    """docs/parameters.md is `vfc params --markdown`: regenerate it when a parameter changes."""
    assert (ROOT / "docs" / "parameters.md").read_text() == config.parameters_doc()


def test_every_parameter_is_in_the_doc_once():
    text = (ROOT / "docs" / "parameters.md").read_text()
    for p in config.PARAMS:
        assert text.count(f"| {p.name} |") == 1, p.name
