"""editors/render.py, the picture in docs/editors.md, short of the Chromium capture:
the diagnostics come from the real ``rewardc lsp`` and land under the text they name."""

import re
from pathlib import Path

import pytest

from render import Server, colour, diagnostics, render_file, utf16_to_index
from rewardc import cli
from textmate import Grammar

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def server():
    s = Server([str(cli.BINARY), "lsp"])
    s.send("initialize", {"processId": None, "rootUri": None, "capabilities": {}}, request=True)
    s.wait(lambda m: m.get("id") == 1)
    s.send("initialized", {})
    yield s
    s.close()
    assert s.process.returncode == 0


def underlined(page: str) -> list[tuple[str, str]]:
    """(text, colour of the squiggle) of every underlined span of the page."""
    return re.findall(r'underline wavy (#[0-9a-f]+)">([^<]*)<', page)


def test_errors_are_underlined_where_the_server_puts_them(server: Server) -> None:
    path = ROOT / "tests/ui/invalid/multiple_errors.reward"
    found = diagnostics(server, path)
    codes = sorted(d["code"] for d in found)
    assert codes == ["E0002", "E0003", "E0004", "E0004", "E0005", "E0011"], codes
    page = render_file(Grammar.load(), path, found)
    red = "#f14c4c"
    assert (red, "gaol") in underlined(page) and (red, "nrom") in underlined(page)
    assert "help: did you mean `goal`?" in page and "6 problems" in page


def test_a_lint_is_a_warning_and_a_valid_file_is_highlighted(server: Server) -> None:
    path = ROOT / "rewards/paper/axes_priority.reward"
    found = diagnostics(server, path)
    page = render_file(Grammar.load(), path, found)
    assert ("#cca700", "axes") in underlined(page)  # W0001, a warning
    assert f'color:{colour("storage.type.declaration.reward")}">input<' in page
    assert f'color:{colour("comment.line.number-sign.reward")}"># Vanilla' in page


def test_positions_count_utf16_units() -> None:
    assert utf16_to_index("a\U0001f600b", 3) == 2
    assert utf16_to_index("abc", 9) == 3
