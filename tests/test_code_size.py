"""Rooms stay small: no module of the package over 600 lines, no function over 80 (issue 20).

A module that grows past the limit has taken a second job; split it along its jobs rather than
raising the limit."""

import ast
from pathlib import Path

import pytest

PACKAGE_ROOT = Path(__file__).resolve().parents[1] / "lerobot_a0"
MAX_MODULE_LINES = 600
MAX_FUNCTION_LINES = 80
MODULES = sorted(PACKAGE_ROOT.rglob("*.py"))


def _name(path: Path) -> str:
    return str(path.relative_to(PACKAGE_ROOT.parent))


def long_functions(source: str, limit: int) -> list[tuple[str, int]]:
    """(qualified name, lines) of every function or method longer than ``limit`` lines."""
    found = []

    def visit(node, prefix):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                name = f"{prefix}{child.name}"
                if not isinstance(child, ast.ClassDef):
                    lines = child.end_lineno - child.lineno + 1
                    if lines > limit:
                        found.append((name, lines))
                visit(child, f"{name}.")

    visit(ast.parse(source), "")
    return found


@pytest.mark.parametrize("path", MODULES, ids=_name)
def test_module_is_short(path):
    lines = len(path.read_text().splitlines())
    assert lines <= MAX_MODULE_LINES, f"{_name(path)} has {lines} lines (> {MAX_MODULE_LINES}): split it."


@pytest.mark.parametrize("path", MODULES, ids=_name)
def test_functions_are_short(path):
    too_long = long_functions(path.read_text(), MAX_FUNCTION_LINES)
    assert not too_long, f"{_name(path)}: functions over {MAX_FUNCTION_LINES} lines: {too_long}"


def test_the_check_finds_a_long_method():
    body = "\n".join(f"        x = {i}" for i in range(MAX_FUNCTION_LINES))
    source = f"class A:\n    def short(self):\n        pass\n\n    def long(self):\n{body}\n"
    assert long_functions(source, MAX_FUNCTION_LINES) == [("A.long", MAX_FUNCTION_LINES + 1)]
