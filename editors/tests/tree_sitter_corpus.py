"""A tree-sitter grammar's corpus (``test/corpus``) run as ``tree-sitter test`` runs it.

The files are read as tree-sitter-cli 0.27.1 reads them (``crates/cli/src/test.rs``):
a case opens with a line of three or more ``=`` (a suffix after them, such as
``===|||``, is then required of every delimiter of the file), its name (the lines
up to the first attribute), attribute lines (``:skip``, ``:error``,
``:platform(os)``, ``:fail-fast``), a closing ``=`` line; then the source, the
longest ``---`` line of the case (the later of equal ones), and the expected
S-expression, whitespace collapsed and lines starting with ``;`` left out.
The tree is the parser's ``ts_node_string``; its field names are compared only
when the expected S-expression has one (``name: (``), as the CLI does. An
``:error`` case passes when the tree has an error. ``:cst`` and
``:language(name)`` (a rendered tree, other grammars) are refused, and so is a
case without a ``---`` line, which the CLI would drop without a word.
"""

from __future__ import annotations

import ctypes
import difflib
import re
import sys
from dataclasses import dataclass
from pathlib import Path

from tree_sitter import Language, Parser

#: Rust's `std::env::consts::OS`, which `:platform(...)` names.
OS = {"darwin": "macos", "win32": "windows"}.get(sys.platform, sys.platform.rstrip("0123456789"))


def load_language(library: Path) -> Language:
    """The language of a compiled parser, handed over as the capsule the bindings take."""
    lib = ctypes.CDLL(str(library))
    lib.tree_sitter_reward.restype = ctypes.c_void_p
    new_capsule = ctypes.pythonapi.PyCapsule_New
    new_capsule.restype = ctypes.py_object
    new_capsule.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_void_p]
    return Language(new_capsule(lib.tree_sitter_reward(), b"tree_sitter.Language", None))


@dataclass(frozen=True)
class Case:
    """One case of a corpus file."""

    file: str  # the file's name without its extension: the CLI's group
    name: str
    source: bytes
    expected: str  # normalized
    has_fields: bool
    skip: bool = False
    error: bool = False

    def __str__(self) -> str:
        return f"{self.file}: {self.name}"


def is_space(c: str) -> bool:
    """Rust's `char::is_whitespace` (Python's `isspace` also takes U+001C-U+001F)."""
    return c.isspace() and not "\x1c" <= c <= "\x1f"


def delimiter(line: str, c: str) -> tuple[int, str] | None:
    """A line of three or more ``c``: their count and what follows them (the suffix)."""
    n = len(line) - len(line.lstrip(c))
    return (n, line[n:].rstrip("\r\n")) if n >= 3 else None


def suffix_matches(first: str | None, suffix: str) -> bool:
    return suffix == first if first is not None else suffix == ""


@dataclass
class _Header:
    name: str
    skip: bool
    error: bool
    platform: bool
    body: int  # the line after the closing `=` line


def _header(lines: list[str], first: str | None, start: int, where: str) -> _Header | None:
    opening = delimiter(lines[start], "=")
    if opening is None or not suffix_matches(first, opening[1]):
        return None
    name, seen_marker, skip, error, platform = "", False, False, False, None
    n = start + 1
    while n < len(lines):
        closing = delimiter(lines[n], "=")
        if closing is not None and suffix_matches(first, closing[1]):
            break
        trimmed = lines[n].strip()
        # A blank line in the name region: a literal `===` in a source, not a header.
        if not trimmed and not seen_marker:
            return None
        head = trimmed.split("(", 1)[0]
        argument = re.fullmatch(r":[\w-]+\((.*)\)", trimmed)
        if head == ":skip":
            seen_marker = skip = True
        elif head == ":error":
            seen_marker = error = True
        elif head == ":fail-fast":
            seen_marker = True  # it stops the CLI's run at a failure; here each case is reported anyway
        elif head == ":cst" or (head == ":language" and argument):
            raise ValueError(f"{where}:{n + 1}: `{trimmed}` is not supported here")
        elif head in (":platform", ":language"):
            # Without an argument the CLI reads nothing from the line.
            if argument:
                seen_marker = True
                platform = bool(platform) or argument.group(1).strip() == OS
        elif not seen_marker:
            name += lines[n]
        n += 1
    if n >= len(lines):
        return None  # no closing line
    # Both `:skip` and `:error`: the CLI drops `:error`.
    return _Header(name.rstrip(), skip, error and not skip, platform is not False, n + 1)


def normalize(raw: str) -> tuple[str, bool]:
    """The expected S-expression on one line, and whether it names fields."""
    out: list[str] = []
    space = False
    for line in raw.split("\n"):
        if line.lstrip().startswith(";"):
            continue
        for c in line.removesuffix("\r"):
            if is_space(c):
                if not space and out:
                    out.append(" ")
                    space = True
            else:
                if c == ")" and space:
                    out.pop()
                out.append(c)
                space = False
        if out and not space:
            out.append(" ")
            space = True
    text = "".join(out).rstrip()
    return text, ": (" in text


def _case(body: list[str], first: str | None, header: _Header, file: str, where: str) -> Case:
    best, best_len = None, 0
    for j, line in enumerate(body):
        divider = delimiter(line, "-")
        # The longest; of equal ones the later (an earlier one is part of the source).
        if divider is not None and suffix_matches(first, divider[1]) and divider[0] + len(divider[1]) >= best_len:
            best, best_len = j, divider[0] + len(divider[1])
    if best is None:
        raise ValueError(f"{where}: `{header.name}` has no `---` line")
    source = "".join(body[:best]).encode()
    source = source.removesuffix(b"\n").removesuffix(b"\r")
    expected, has_fields = normalize("".join(body[best + 1 :]))
    skip = header.skip or not header.platform
    return Case(file, header.name, source, expected, has_fields, skip, header.error)


def read_file(path: Path) -> list[Case]:
    """The cases of one corpus file."""
    text = path.read_text()
    # Lines with their ends, split at `\n` only (Rust's `split_inclusive`).
    lines = [line for line in re.split(r"(?<=\n)", text) if line]
    # The suffix of the file's first `=` line that has one.
    first = next((d[1] for d in (delimiter(line, "=") for line in lines) if d and d[1]), None)
    where = str(path)
    cases: list[Case] = []
    pending: tuple[_Header, int] | None = None
    n = 0
    while n < len(lines):
        header = _header(lines, first, n, where)
        if header is None:
            n += 1
            continue
        if pending:
            cases.append(_case(lines[pending[0].body : n], first, pending[0], path.stem, where))
        pending = (header, n)
        n = header.body
    if pending:
        cases.append(_case(lines[pending[0].body :], first, pending[0], path.stem, where))
    return cases


def read_corpus(path: Path) -> list[Case]:
    """Every case below ``path`` (a file or a folder), in the CLI's order: names sorted, hidden files left out."""
    if path.is_file():
        return read_file(path)
    return [case for child in sorted(path.iterdir()) if not child.name.startswith(".") for case in read_corpus(child)]


def strip_fields(sexp: str) -> str:
    """`` word: (`` becomes `` (`` (the CLI's `strip_sexp_fields`)."""
    return re.sub(r"(?<= )\w+: \(", "(", sexp, flags=re.ASCII)


def pretty(sexp: str) -> list[str]:
    """One node a line, indented by depth, a field name before its node."""
    tokens = re.findall(r"\"(?:[^\"\\]|\\.)*\"|'(?:[^'\\]|\\.)*'|[()]|[^\s()]+", sexp)
    lines: list[str] = []
    depth, field = 0, ""
    for t in tokens:
        if t == "(":
            lines.append("  " * depth + field + "(")
            depth, field = depth + 1, ""
        elif t == ")":
            lines[-1] += ")"
            depth -= 1
        elif t.endswith(":"):
            field = t + " "
        elif lines:
            lines[-1] += t if lines[-1].endswith("(") else " " + t
        else:
            lines.append(t)
    return lines


def check(parser: Parser, case: Case) -> str | None:
    """None if the case passes, else what failed: its name and the expected and actual trees as a diff."""
    root = parser.parse(case.source).root_node
    actual = str(root)
    if case.error:
        if root.has_error:
            return None
        return f"{case}: expected an error, got\n" + "\n".join(pretty(actual))
    if not case.has_fields:
        actual = strip_fields(actual)
    if actual == case.expected:
        return None
    diff = difflib.unified_diff(pretty(case.expected), pretty(actual), "expected", "actual", lineterm="")
    return f"{case}:\n" + "\n".join(diff)
