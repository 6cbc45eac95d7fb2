"""Neovim with editors/nvim on `.reward` files, captured from a terminal, for docs/editors.md.

Runs Debian's Neovim (0.7.2) in a detached tmux session with the plugin of
editors/nvim (the tree-sitter parser built by ``make nvim-parser``, the
server ``target/release/rewardc``), waits until the server's diagnostics are
on screen, takes the screen with ``tmux capture-pane -e`` (text and colours)
and draws it into a PNG, one cell per character in DejaVu Sans Mono::

    .venv/bin/python editors/nvim_screenshot.py docs/editors-nvim.png \\
        rewards/paper/axes_priority.reward tests/ui/invalid/multiple_errors.reward

Nothing is drawn that the terminal did not show: the picture is the
terminal's grid of characters and colours as tmux recorded it.
"""

from __future__ import annotations

import argparse
import re
import shlex
import subprocess
import tempfile
import time
from dataclasses import dataclass, replace
from pathlib import Path

from PIL import Image, ImageDraw, ImageFont

ROOT = Path(__file__).resolve().parents[1]
FONT = "/usr/share/fonts/truetype/dejavu/DejaVuSansMono.ttf"
FONT_BOLD = "/usr/share/fonts/truetype/dejavu/DejaVuSansMono-Bold.ttf"
FONT_SIZE = 15
DEFAULT_FG = (212, 212, 212)
DEFAULT_BG = (24, 24, 24)
#: The 16 ANSI colours (xterm's), for SGR 30-37, 90-97 and 38;5;0-15.
ANSI16 = [
    (0, 0, 0), (205, 0, 0), (0, 205, 0), (205, 205, 0), (0, 0, 238), (205, 0, 205), (0, 205, 205), (229, 229, 229),
    (127, 127, 127), (255, 0, 0), (0, 255, 0), (255, 255, 0), (92, 92, 255), (255, 0, 255), (0, 255, 255),
    (255, 255, 255),
]  # fmt: skip

#: Neovim's setup for the picture: the plugin, its parser, colours, diagnostics with their codes.
INIT = """
vim.opt.runtimepath:prepend({plugin!r})
vim.opt.runtimepath:append({parser_dir!r})
vim.o.termguicolors = true
vim.o.background = "dark"
vim.o.number = true
vim.o.signcolumn = "yes"
vim.o.laststatus = 2
vim.o.showmode = false
vim.o.shortmess = vim.o.shortmess .. "I"
vim.cmd("filetype on")
vim.cmd("syntax off")
vim.diagnostic.config({{
  virtual_text = {{ format = function(d) return d.code .. " " .. d.message end }},
  severity_sort = true,
}})
require("rewardc").setup({{ cmd = {{ {rewardc!r}, "lsp" }} }})
-- The first file's window as tall as that file, the second gets the rest.
vim.api.nvim_create_autocmd("VimEnter", {{
  callback = function() vim.cmd("1resize " .. (vim.api.nvim_buf_line_count(vim.fn.winbufnr(1)) + 1)) end,
}})
"""


@dataclass(frozen=True)
class Style:
    fg: tuple[int, int, int] | None = None
    bg: tuple[int, int, int] | None = None
    bold: bool = False
    underline: bool = False
    underline_colour: tuple[int, int, int] | None = None
    reverse: bool = False


def colour_256(n: int) -> tuple[int, int, int]:
    if n < 16:
        return ANSI16[n]
    if n < 232:
        n -= 16
        steps = [0, 95, 135, 175, 215, 255]
        return steps[n // 36], steps[(n // 6) % 6], steps[n % 6]
    grey = 8 + 10 * (n - 232)
    return grey, grey, grey


def extended_colour(values: list[str]) -> tuple[tuple[int, int, int] | None, int]:
    """The colour at the start of ``values`` (after 38, 48 or 58): the colour and how many values it took."""
    if values[:1] == ["2"] and len(values) >= 4:
        return (int(values[1]), int(values[2]), int(values[3])), 4
    if values[:1] == ["5"] and len(values) >= 2:
        return colour_256(int(values[1])), 2
    return None, len(values)


def apply_sgr(style: Style, text: str) -> Style:
    """``style`` after the SGR sequence ``ESC [ text m``."""
    groups = text.split(";") if text else ["0"]
    i = 0
    while i < len(groups):
        group = groups[i]
        if ":" in group:  # sub-parameters: 4:3 (undercurl), 58:2::R:G:B, 38:2::R:G:B
            head, *rest = group.split(":")
            if head == "4":
                style = replace(style, underline=rest[:1] != ["0"])
            elif head in ("38", "48", "58"):
                rest = [rest[0], *[v for v in rest[1:] if v != ""]][: 4 if rest[:1] == ["2"] else 2]
                style = replace(style, **{KEYS[head]: extended_colour(rest)[0]})
            i += 1
            continue
        n = int(group) if group.isdigit() else -1
        if n in (38, 48, 58):
            value, used = extended_colour(groups[i + 1 :])
            style, i = replace(style, **{KEYS[group]: value}), i + 1 + used
            continue
        if n == 0:
            style = Style()
        elif n in (1, 22):
            style = replace(style, bold=n == 1)
        elif n in (4, 24):
            style = replace(style, underline=n == 4)
        elif n in (7, 27):
            style = replace(style, reverse=n == 7)
        elif n in (39, 49, 59):
            style = replace(style, **{KEYS[str(n - 1)]: None})
        elif 30 <= n <= 37 or 90 <= n <= 97:
            style = replace(style, fg=ANSI16[n - 30 if n < 90 else n - 82])
        elif 40 <= n <= 47 or 100 <= n <= 107:
            style = replace(style, bg=ANSI16[n - 40 if n < 100 else n - 92])
        i += 1
    return style


KEYS = {"38": "fg", "48": "bg", "58": "underline_colour"}


def parse_screen(captured: str) -> list[list[tuple[str, Style]]]:
    """The grid of (character, style) cells that `tmux capture-pane -e -p` printed."""
    rows = []
    style = Style()  # tmux writes only changes: a style runs on across lines
    for line in captured.split("\n"):
        row: list[tuple[str, Style]] = []
        for m in re.finditer(r"\x1b\[([0-9;:]*)m|\x1b[^\[]|(.)", line):
            if m.group(2) is not None:
                row.append((m.group(2), style))
            elif m.group(0).startswith("\x1b["):
                style = apply_sgr(style, m.group(1))
        rows.append(row)
    return rows


def draw(rows: list[list[tuple[str, Style]]], width: int, out: Path) -> None:
    font = ImageFont.truetype(FONT, FONT_SIZE)
    bold = ImageFont.truetype(FONT_BOLD, FONT_SIZE)
    cell_w = round(font.getlength("M"))
    ascent, descent = font.getmetrics()
    cell_h = ascent + descent + 2
    pad = 10
    image = Image.new("RGB", (width * cell_w + 2 * pad, len(rows) * cell_h + 2 * pad), DEFAULT_BG)
    pen = ImageDraw.Draw(image)
    for y, row in enumerate(rows):
        for x, (char, style) in enumerate(row):
            fg, bg = style.fg or DEFAULT_FG, style.bg or DEFAULT_BG
            if style.reverse:
                fg, bg = bg, fg
            left, top = pad + x * cell_w, pad + y * cell_h
            if bg != DEFAULT_BG:
                pen.rectangle([left, top, left + cell_w - 1, top + cell_h - 1], fill=bg)
            if char != " ":
                pen.text((left, top + 1), char, font=bold if style.bold else font, fill=fg)
            if style.underline:
                line_y = top + ascent + 3
                colour = style.underline_colour or fg
                # An undercurl, drawn as a zigzag of the cell's width.
                points = [(left + i, line_y + (1 if (i // 2) % 2 else -1)) for i in range(0, cell_w + 1, 2)]
                pen.line(points, fill=colour, width=1)
    image.save(out)


def tmux(*args: str) -> str:
    return subprocess.run(["tmux", *args], check=True, capture_output=True, text=True).stdout


def capture(files: list[Path], rewardc: Path, parser: Path, columns: int, lines: int, expect: list[str]) -> str:
    session = f"rewardc-shot-{int(time.time())}"
    with tempfile.TemporaryDirectory() as tmp:
        init = Path(tmp) / "init.lua"
        init.write_text(
            INIT.format(
                plugin=str(ROOT / "editors/nvim"), parser_dir=str(parser.parent.parent), rewardc=str(rewardc.resolve())
            )
        )
        opens = " ".join(shlex.quote(str(f)) for f in files)
        command = f"TERM=tmux-256color nvim -u {shlex.quote(str(init))} -i NONE -n -o {opens}"
        tmux("-f", "/dev/null", "new-session", "-d", "-s", session, "-x", str(columns), "-y", str(lines), command)
        try:
            tmux("set-option", "-t", session, "status", "off")
            deadline = time.monotonic() + 60
            while True:
                text = tmux("capture-pane", "-p", "-t", session)
                if all(e in text for e in expect):
                    break
                if time.monotonic() > deadline:
                    raise SystemExit(f"timed out waiting for {expect} on screen:\n{text}")
                time.sleep(0.5)
            time.sleep(1.0)  # the last diagnostics drawn
            return tmux("capture-pane", "-p", "-e", "-t", session)
        finally:
            tmux("kill-session", "-t", session)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("out", type=Path)
    parser.add_argument("files", type=Path, nargs="+")
    parser.add_argument("--rewardc", type=Path, default=ROOT / "target/release/rewardc")
    parser.add_argument("--parser", type=Path, default=ROOT / "target/tree-sitter/nvim/parser/reward.so")
    parser.add_argument("--columns", type=int, default=140)
    parser.add_argument("--lines", type=int, default=34)
    parser.add_argument("--expect", action="append", default=[], help="text to wait for on screen (repeatable)")
    args = parser.parse_args()
    screen = capture(args.files, args.rewardc, args.parser, args.columns, args.lines, args.expect)
    draw(parse_screen(screen), args.columns, args.out)


if __name__ == "__main__":
    main()
