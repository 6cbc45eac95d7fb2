"""The TextMate grammar of editors/vscode over the repository's valid rewards.

This is not VS Code's engine (vscode-textmate with oniguruma comes from npm,
which the build machine cannot reach): it applies the grammar's patterns the
way TextMate does for single-line rules (at each position the earliest match
wins, ties go to the first pattern) with Python's `re`, which accepts every
pattern the grammar uses. It checks that the patterns compile, that every
character of a valid file other than whitespace gets a scope, and that
keywords, types, numbers, comments, sources and built-ins get theirs.
"""

import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
GRAMMAR = json.loads((ROOT / "editors/vscode/syntaxes/reward.tmLanguage.json").read_text())


def rules(patterns: list[dict[str, object]]) -> list[dict[str, object]]:
    out: list[dict[str, object]] = []
    for p in patterns:
        include = p.get("include")
        if isinstance(include, str):
            out.extend(rules([GRAMMAR["repository"][include.lstrip("#")]]))
        elif "patterns" in p:
            out.extend(rules(p["patterns"]))  # type: ignore[arg-type]
        else:
            out.append(p)
    return out


RULES = [(re.compile(str(r["match"])), r) for r in rules(GRAMMAR["patterns"])]


def tokenize(line: str) -> list[tuple[int, int, str]]:
    """Scopes of `line` as (start, end, scope), the capture groups' where a rule has them."""
    pos, out = 0, []
    while pos < len(line):
        best = None
        for rx, rule in RULES:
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
                    out.append((m.start(int(group)), m.end(int(group)), scope["name"]))
        else:
            out.append((m.start(), m.end(), str(rule["name"])))
        pos = m.end()
    return out


def valid_files() -> list[Path]:
    files = sorted((ROOT / "rewards").rglob("*.reward")) + sorted((ROOT / "tests/ui/valid").glob("*.reward"))
    assert len(files) > 20
    return files


@pytest.mark.parametrize("path", valid_files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_every_character_of_a_valid_file_is_scoped(path: Path) -> None:
    for n, line in enumerate(path.read_text().splitlines(), 1):
        covered = [False] * len(line)
        for start, end, _ in tokenize(line):
            covered[start:end] = [True] * (end - start)
        missing = [i for i, c in enumerate(line) if not c.isspace() and not covered[i]]
        assert not missing, f"{path.name}:{n}: column {missing[0] + 1} has no scope: {line!r}"


def scopes(text: str) -> dict[str, str]:
    return {text[s:e]: scope for s, e, scope in tokenize(text)}


def test_each_kind_of_token_gets_its_scope() -> None:
    line = "input grip: vec3 in -1.5e2 .. 2 from observation[0:3]  # where"
    s = scopes(line)
    assert s["input"] == "storage.type.declaration.reward"
    assert s["grip"] == "entity.name.variable.reward"
    assert s["vec3"] == "storage.type.reward"
    assert s["1.5e2"] == "constant.numeric.reward"
    assert s["observation"] == "variable.language.source.reward"
    assert s["# where"] == "comment.line.number-sign.reward"
    s = scopes("term t = if success then -clamp(d, 0, 1) else tolerance(x, 0, 1, 0.1, gaussian)")
    assert s["clamp"] == s["tolerance"] == "support.function.builtin.reward"
    assert s["if"] == s["then"] == s["else"] == "keyword.control.conditional.reward"
    assert s["gaussian"] == "constant.other.sigmoid.reward"
    assert s["success"] == "variable.language.success.reward"
    assert scopes("reward axes")["axes"] == "entity.name.type.reward"
    assert scopes("let d = g.x")["x"] == "variable.other.member.reward"
