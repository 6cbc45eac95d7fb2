"""Neovim (Debian's 0.7.2, headless) as the client of `rewardc lsp`, through editors/nvim.

editors/tests/nvim_lsp.lua drives the editor and prints one line per check;
each check is a test here.
"""

from __future__ import annotations

import os
import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
REWARDC = Path(os.environ.get("REWARDC", ROOT / "target/release/rewardc")).resolve()
NVIM = os.environ.get("NVIM", "nvim")
NVIM_PARSER = Path(os.environ.get("NVIM_PARSER", ROOT / "target/tree-sitter/nvim/parser/reward.so"))
SCRIPT = ROOT / "editors/tests/nvim_lsp.lua"

#: Every check the script makes, by name; a check it did not report fails.
CHECKS = [
    "filetype of a .reward file",
    "a client attached",
    "six errors, as `rewardc check` reports them (codes and ranges)",
    "E0003 `gaol` is an error under `gaol` (line 6, columns 24-27)",
    "hover on the built-in `dist` shows its signature and doc line",
    "hover on the input `achieved` (file with errors) shows its declaration and source",
    "hover on the let `gap` (file with an error) shows its type and computed range",
    "the lints of `rewardc check` (codes and ranges)",
    "W0001 on the term `axes` is a warning on its line",
    "tree-sitter parses the file without errors",
    "tree-sitter highlighting is on",
    "tree-sitter captures: `input` a keyword, `vec3` a type, `observation` a source",
    "the lines are where the checks expect them",
    "hover on the input `grip` shows type, source and declared range",
    "hover on the built-in `abs` shows its signature",
    "hover on the let `d` shows its type and computed range",
    "go to definition of `goal` lands on `input goal`",
    "references of `threshold`: its declaration and its use",
    "rename applied to the buffer",
    "formatting applied to the buffer is `rewardc fmt`",
    "completion after `tol` offers `tolerance` with its signature",
    "a typo typed into the buffer is reported where it is",
    "fixing it clears the error, and the lints are back",
]


@pytest.fixture(scope="module")
def report() -> dict[str, str]:
    """Each check's line of output (`ok   NAME` or `FAIL NAME | what was seen`), by name."""
    env = {**os.environ, "REWARDC_ROOT": str(ROOT), "REWARDC": str(REWARDC)}
    command = [NVIM, "--headless", "-u", "NONE", "-i", "NONE", "-n", "-c", f"luafile {SCRIPT}"]
    done = subprocess.run(command, env=env, capture_output=True, text=True, timeout=300, cwd=ROOT)
    lines: dict[str, str] = {}
    for line in done.stdout.splitlines():
        m = re.match(r"(ok  |FAIL) (.*?)(?: \| .*)?$", line)
        if m:
            lines[m.group(2)] = line
    failed = [line for line in done.stdout.splitlines() if line.startswith("FAIL")]
    # The exit status counts the failures.
    assert done.returncode == len(failed), (done.returncode, done.stdout, done.stderr)
    assert "the script stopped" not in done.stdout, done.stdout
    return lines


@pytest.mark.parametrize("name", CHECKS)
def test_neovim_sees(report: dict[str, str], name: str) -> None:
    assert name in report, f"not reported: {name}"
    assert report[name].startswith("ok"), report[name]


def test_the_script_reports_every_check_it_makes(report: dict[str, str]) -> None:
    assert sorted(report) == sorted(CHECKS)
