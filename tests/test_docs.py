"""The documentation's set-up commands are the README's, and every tutorial script is one the gallery can list.

The documentation itself is built (every tutorial run, warnings as errors) by
the second step of ``.ci/run``; these checks need no Sphinx and run with the
test suite.
"""

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"


def readme_commands() -> list[str]:
    """The README's indented command lines (set-up, tests, documentation)."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    return [line.strip() for line in text.splitlines() if line.startswith("    python3 -m venv .venv")]


def test_getting_started_shows_the_readme_commands():
    commands = readme_commands()
    assert len(commands) == 3, commands  # install and reproduce, tests, documentation
    page = (DOCS / "getting_started.rst").read_text(encoding="utf-8")
    for command in commands:
        assert f"   {command}\n" in page, f"docs/getting_started.rst lacks the README's command: {command}"


def test_the_documentation_command_builds_with_warnings_as_errors():
    command = readme_commands()[-1]
    assert "'.[docs]'" in command and "sphinx-build -W" in command and command.endswith("docs docs/_build/html")
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    assert command in ci, ".ci/run does not build the documentation with the README's command"


def test_every_tutorial_has_a_title_and_an_order_number():
    scripts = sorted((DOCS / "gallery").glob("*.py"))
    assert scripts
    for script in scripts:
        assert re.fullmatch(r"plot_\d\d_[a-z0-9_]+\.py", script.name), (
            f"{script.name}: tutorials are named plot_NN_topic.py (NN orders the page in the index)")
        docstring = ast.get_docstring(ast.parse(script.read_text(encoding="utf-8")))
        assert docstring, f"{script.name} has no module docstring (the page's title and introduction)"
        title, underline = docstring.splitlines()[:2]
        assert title and set(underline) == {"="} and len(underline) >= len(title), (
            f"{script.name}: the docstring must start with a title underlined with '='")
