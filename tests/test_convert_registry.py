import pytest

from lerobot_a0.convert import cli
from lerobot_a0.convert.registry import available_sources, get_source, register_source

SOURCES = ["a0-dataset", "hoi4d", "droid", "pixmo", "maniskill", "lerobot"]


def test_every_source_module_registers_its_source_in_cli_order():
    assert [source.name for source in available_sources()] == SOURCES
    help_lines = cli.build_parser().format_help().splitlines()
    names = [line.split()[0] for line in help_lines if line.startswith("    ")]
    listed = [name for name in names if name in SOURCES]
    assert listed == SOURCES


def test_an_unknown_source_names_the_known_ones():
    with pytest.raises(ValueError) as error:
        get_source("rlds")
    assert str(error.value) == (
        "Unknown conversion source 'rlds'; known sources: a0-dataset, droid, hoi4d, lerobot, maniskill, "
        "pixmo."
    )


def test_a_name_cannot_be_taken_twice():
    with pytest.raises(ValueError, match="A conversion source named 'hoi4d' is already registered"):
        register_source("hoi4d", "another HOI4D reader", lambda parser: None, lambda args: None)
    assert get_source("hoi4d").help.startswith("raw HOI4D")
