"""The TextMate grammar of editors/vscode, applied with Python's ``re``.

Not VS Code's engine (vscode-textmate with oniguruma comes from npm): it
applies the grammar's patterns the way TextMate does for single-line rules (at
each position the earliest match wins, ties go to the first pattern), which is
all the grammar uses, and every pattern it holds is also a Python regular
expression. Read by the grammar's test (python/tests/test_textmate_grammar.py)
and by the picture in docs/editors.md (editors/render.py).
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

GRAMMAR_PATH = Path(__file__).resolve().parent / "vscode/syntaxes/reward.tmLanguage.json"

#: A scoped piece of a line: (start, end, scope name).
Token = tuple[int, int, str]


class Grammar:
    """The grammar's single-line rules, flattened in the order TextMate tries them."""

    def __init__(self, grammar: dict[str, Any]) -> None:
        self.grammar = grammar
        self.rules = [(re.compile(str(r["match"])), r) for r in self._flatten(grammar["patterns"])]

    @classmethod
    def load(cls, path: Path = GRAMMAR_PATH) -> Grammar:
        return cls(json.loads(path.read_text()))

    def _flatten(self, patterns: list[dict[str, Any]]) -> list[dict[str, Any]]:
        out: list[dict[str, Any]] = []
        for p in patterns:
            include = p.get("include")
            if isinstance(include, str):
                out.extend(self._flatten([self.grammar["repository"][include.lstrip("#")]]))
            elif "patterns" in p:
                out.extend(self._flatten(p["patterns"]))
            else:
                out.append(p)
        return out

    def tokenize(self, line: str) -> list[Token]:
        """Scopes of ``line``, the capture groups' where a rule has them; unscoped text is left out."""
        pos, out = 0, []
        while pos < len(line):
            best = None
            for rx, rule in self.rules:
                m = rx.search(line, pos)
                if m and m.end() > m.start() and (best is None or m.start() < best[0].start()):
                    best = (m, rule)
            if best is None:
                break
            m, rule = best
            captures = rule.get("captures")
            if isinstance(captures, dict):
                for group, scope in captures.items():
                    if m.group(int(group)) is not None:
                        out.append((m.start(int(group)), m.end(int(group)), str(scope["name"])))
            else:
                out.append((m.start(), m.end(), str(rule["name"])))
            pos = m.end()
        return out
