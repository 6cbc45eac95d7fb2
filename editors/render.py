"""Renders reward files as an editor shows them, for the picture in docs/editors.md.

Each file is highlighted with the TextMate grammar of editors/vscode (applied
by editors/textmate.py) and underlined where ``rewardc lsp`` reports a
diagnostic, with the server's messages listed below it the way an editor's
problems panel lists them. The HTML page is captured by headless Chromium
(Debian's ``chromium`` package)::

    .venv/bin/python editors/render.py docs/editors.png \\
        rewards/paper/axes_priority.reward tests/ui/invalid/multiple_errors.reward

``--html PAGE`` keeps the page; ``--rewardc PATH`` names the server's binary
(default: ``rewardc`` on ``PATH``).
"""

from __future__ import annotations

import argparse
import html
import json
import queue
import shutil
import subprocess
import sys
import tempfile
import threading
from pathlib import Path
from typing import IO, Any

from PIL import Image, ImageChops

from textmate import Grammar

#: Colours of scopes (VS Code's Dark+ theme), by the longest matching prefix.
THEME = {
    "comment": "#6a9955",
    "constant.numeric": "#b5cea8",
    "constant.language": "#569cd6",
    "constant.other.sigmoid": "#4fc1ff",
    "entity.name.type": "#4ec9b0",
    "entity.name.variable": "#9cdcfe",
    "entity.name.function": "#dcdcaa",
    "keyword.control": "#c586c0",
    "keyword.other": "#569cd6",
    "keyword.operator": "#d4d4d4",
    "keyword.operator.range": "#c586c0",
    "punctuation": "#d4d4d4",
    "storage.type.declaration": "#569cd6",
    "storage.type": "#4ec9b0",
    "support.function.builtin": "#dcdcaa",
    "variable.language": "#4fc1ff",
    "variable.other": "#9cdcfe",
}
#: LSP severities: 1 error, 2 warning, 3 information, 4 hint.
SEVERITY = {1: ("error", "#f14c4c"), 2: ("warning", "#cca700"), 3: ("info", "#3794ff"), 4: ("hint", "#a0a0a0")}
BACKGROUND = (30, 30, 30)


def colour(scope: str) -> str:
    best = max((p for p in THEME if scope == p or scope.startswith(p + ".")), key=len, default=None)
    return THEME[best] if best else "#d4d4d4"


class Server:
    """``rewardc lsp`` over pipes: JSON-RPC messages framed by ``Content-Length``."""

    def __init__(self, command: list[str]) -> None:
        self.process = subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.PIPE)
        self.messages: queue.Queue[dict[str, Any]] = queue.Queue()
        assert self.process.stdout is not None
        threading.Thread(target=self._read, args=(self.process.stdout,), daemon=True).start()
        self.next_id = 0

    def _read(self, stream: IO[bytes]) -> None:
        while True:
            length = None
            while (line := stream.readline().strip()) != b"":
                name, _, value = line.partition(b":")
                if name.lower() == b"content-length":
                    length = int(value)
            if length is None:
                return
            self.messages.put(json.loads(stream.read(length)))

    def send(self, method: str, params: object, *, request: bool = False) -> int | None:
        message: dict[str, object] = {"jsonrpc": "2.0", "method": method, "params": params}
        if request:
            self.next_id += 1
            message["id"] = self.next_id
        body = json.dumps(message).encode()
        assert self.process.stdin is not None
        self.process.stdin.write(b"Content-Length: %d\r\n\r\n%s" % (len(body), body))
        self.process.stdin.flush()
        return self.next_id if request else None

    def wait(self, test: Any, timeout: float = 30) -> dict[str, Any]:
        """The first message from the server that ``test`` accepts."""
        while True:
            message = self.messages.get(timeout=timeout)
            if test(message):
                return message

    def close(self) -> None:
        request = self.send("shutdown", None, request=True)
        self.wait(lambda m: m.get("id") == request)
        self.send("exit", None)
        self.process.wait(timeout=30)


def diagnostics(server: Server, path: Path) -> list[dict[str, Any]]:
    """What the server publishes for ``path`` once it is opened."""
    uri = path.resolve().as_uri()
    item = {"uri": uri, "languageId": "reward", "version": 1, "text": path.read_text()}
    server.send("textDocument/didOpen", {"textDocument": item})
    published = server.wait(
        lambda m: m.get("method") == "textDocument/publishDiagnostics" and m["params"]["uri"] == uri
    )
    found: list[dict[str, Any]] = published["params"]["diagnostics"]
    return found


def utf16_to_index(line: str, column: int) -> int:
    """The index in ``line`` of LSP column ``column`` (counted in UTF-16 code units)."""
    units = 0
    for i, c in enumerate(line):
        if units >= column:
            return i
        units += 2 if ord(c) > 0xFFFF else 1
    return len(line)


def render_file(grammar: Grammar, path: Path, found: list[dict[str, Any]]) -> str:
    lines = path.read_text().splitlines()
    # Per character: its colour, and the severity of the diagnostic underlining it (the worst).
    underline = [[0] * len(line) for line in lines]
    for d in found:
        start, end = d["range"]["start"], d["range"]["end"]
        for n in range(start["line"], min(end["line"], len(lines) - 1) + 1):
            line = lines[n]
            a = utf16_to_index(line, start["character"]) if n == start["line"] else 0
            b = utf16_to_index(line, end["character"]) if n == end["line"] else len(line)
            severity = d.get("severity", 1)
            for i in range(a, min(max(b, a + 1), len(line))):  # an empty range marks one character
                underline[n][i] = min(underline[n][i] or severity, severity)
    rows = []
    for n, line in enumerate(lines):
        colours = ["#d4d4d4"] * len(line)
        for start, end, scope in grammar.tokenize(line):
            colours[start:end] = [colour(scope)] * (end - start)
        cells, i = [], 0
        while i < len(line):
            j = i
            while j < len(line) and (colours[j], underline[n][j]) == (colours[i], underline[n][i]):
                j += 1
            style = f"color:{colours[i]}"
            if underline[n][i]:
                style += f";text-decoration:underline wavy {SEVERITY[underline[n][i]][1]}"
            cells.append(f'<span style="{style}">{html.escape(line[i:j])}</span>')
            i = j
        rows.append(f'<div class="line"><span class="gutter">{n + 1}</span>{"".join(cells)}</div>')
    problems = []
    for d in sorted(found, key=lambda d: (d["range"]["start"]["line"], d["range"]["start"]["character"])):
        kind, tint = SEVERITY[d.get("severity", 1)]
        message = d["message"].splitlines()
        helps = [m for m in message[1:] if m.startswith("help: ")]
        at = f"[{d['range']['start']['line'] + 1}, {d['range']['start']['character'] + 1}]"
        text = html.escape(message[0])
        extra = "".join(f'<div class="help">{html.escape(h)}</div>' for h in helps)
        problems.append(
            f'<div class="problem"><span class="kind" style="color:{tint}">{kind}</span> {text} '
            f'<span class="code">rewardc({html.escape(str(d.get("code", "")))}) {at}</span>{extra}</div>'
        )
    count = f"{len(found)} problem{'s' if len(found) != 1 else ''}" if found else "no problems"
    return (
        f'<section><div class="tab">{html.escape(path.name)}</div>'
        f'<div class="code-area">{"".join(rows)}</div>'
        f'<div class="panel"><div class="panel-title">PROBLEMS · {count}</div>{"".join(problems)}</div></section>'
    )


PAGE = """<!doctype html><html><head><meta charset="utf-8"><style>
body {{ margin: 0; background: rgb{background}; font: 13px/1.5 "DejaVu Sans", sans-serif; color: #cccccc; }}
section {{ margin: 0 0 14px 0; }}
.tab {{ background: #252526; padding: 6px 14px; color: #ffffff; border-top: 1px solid #007acc; width: max-content; }}
.code-area {{ font: 13px/19px "DejaVu Sans Mono", monospace; padding: 8px 0; white-space: pre; }}
.gutter {{ display: inline-block; width: 3em; padding-right: 1.5em; text-align: right; color: #858585; }}
.line span {{ text-decoration-skip-ink: none; text-underline-offset: 3px; }}
.panel {{ border-top: 1px solid #414141; padding: 4px 14px 8px; }}
.panel-title {{ font-size: 11px; letter-spacing: 0.05em; color: #e7e7e7; padding: 4px 0; }}
.problem {{ padding: 2px 0; }}
.kind {{ font-weight: bold; }}
.code {{ color: #8b8b8b; }}
.help {{ color: #a8a8a8; padding-left: 5em; }}
</style></head><body>{body}</body></html>"""


def capture(page: Path, png: Path, width: int, height: int) -> None:
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        sys.exit("error: chromium is not installed (`apt-get install chromium`)")
    subprocess.run(
        [
            chromium,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--hide-scrollbars",
            "--force-device-scale-factor=1",
            f"--window-size={width},{height}",
            f"--screenshot={png}",
            page.as_uri(),
        ],
        check=True,
        capture_output=True,
    )
    # Trim the empty bottom of the window, and store the few colours of text as a palette.
    image = Image.open(png).convert("RGB")
    box = ImageChops.difference(image, Image.new("RGB", image.size, BACKGROUND)).getbbox()
    if box is not None:
        image = image.crop((0, 0, width, min(height, box[3] + 8)))
    image.quantize(colors=64).save(png, optimize=True)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("png", type=Path)
    parser.add_argument("files", type=Path, nargs="+")
    parser.add_argument("--html", type=Path, help="also keep the HTML page here")
    parser.add_argument("--rewardc", default="rewardc", help="the rewardc binary that serves `rewardc lsp`")
    parser.add_argument("--width", type=int, default=1100)
    args = parser.parse_args(argv)

    grammar = Grammar.load()
    server = Server([args.rewardc, "lsp"])
    server.send("initialize", {"processId": None, "rootUri": None, "capabilities": {}}, request=True)
    server.wait(lambda m: m.get("id") == 1)
    server.send("initialized", {})
    sections = [render_file(grammar, path, diagnostics(server, path)) for path in args.files]
    server.close()

    page = PAGE.format(background=BACKGROUND, body="".join(sections))
    lines = sum(len(p.read_text().splitlines()) for p in args.files)
    height = 200 * len(args.files) + 40 * lines
    with tempfile.TemporaryDirectory() as tmp:
        html_path = args.html or Path(tmp) / "page.html"
        html_path.write_text(page)
        capture(html_path.resolve(), args.png, args.width, height)
    print(f"{args.png}: {args.png.stat().st_size} bytes")
    return 0


if __name__ == "__main__":
    sys.exit(main())
