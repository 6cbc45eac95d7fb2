"""The TextMate grammar of editors/vscode over the repository's valid rewards.

The grammar is applied by editors/textmate.py (Python's `re`, not VS Code's
engine, which comes from npm: the build machine cannot reach it). The tests
check that the patterns compile, that every character of a valid file other
than whitespace gets a scope, that every source of a `from` clause (`prev.`
included) gets the source scope, and that keywords, types (`vecN`,
`vec[N]`), numbers, slices, comments, `pi` and `inf`, `tolerance`'s sigmoid
names and every built-in of the reference's table get theirs.
"""

import re
from pathlib import Path

import pytest

from textmate import Grammar

ROOT = Path(__file__).resolve().parents[2]
GRAMMAR = Grammar.load()
tokenize = GRAMMAR.tokenize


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


SOURCE = "variable.language.source.reward"
#: A `from` clause: its source's words (`prev`, then the source's name).
FROM = re.compile(r"\bfrom\s+(?:(prev)\s*\.\s*)?([A-Za-z_]\w*)")


@pytest.mark.parametrize("path", valid_files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_every_source_of_a_valid_file_gets_the_source_scope(path: Path) -> None:
    for n, line in enumerate(path.read_text().splitlines(), 1):
        code = line.split("#", 1)[0]
        scoped = {(s, e): scope for s, e, scope in tokenize(line)}
        for m in FROM.finditer(code):
            for group in (1, 2):
                if m.group(group) is not None:
                    got = scoped.get(m.span(group))
                    assert got == SOURCE, f"{path.name}:{n}: `{m.group(group)}` is {got}: {line!r}"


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


def test_sources_before_the_step() -> None:
    for line in (
        "input o: vec3 from prev.observation[0:3]",
        "input o: vec3 from prev . observation[0:3]",
        "input before: vec3 from prev.achieved_goal",
    ):
        tokens = tokenize(line)
        words = {line[s:e]: scope for s, e, scope in tokens}
        assert words["prev"] == SOURCE, line
        assert words["observation" if "observation" in line else "achieved_goal"] == SOURCE, line
        assert words["."] == "punctuation.accessor.reward", line
        assert words["from"] == "keyword.other.from.reward", line
    # Elsewhere `prev` is a name like any other.
    assert scopes("let prev = 1")["prev"] == "entity.name.variable.reward"
    assert scopes("term t = prev.x")["prev"] == "variable.other.reward"


def test_vectors_slices_and_constants() -> None:
    s = scopes("input q: vec[15] in -pi .. inf from observation[0:15]")
    assert s["vec"] == "storage.type.reward"
    assert s["15"] == "constant.numeric.reward"
    assert s["pi"] == s["inf"] == "constant.language.reward"
    s = scopes("input w: vec78 from observation[27:105]")
    assert s["vec78"] == "storage.type.reward"
    s = scopes("let j = q[7:12].x")
    assert s["q"] == "variable.other.reward"
    assert s["7"] == s["12"] == "constant.numeric.reward"
    assert s[":"] == "punctuation.separator.reward"
    assert s["x"] == "variable.other.member.reward"
    s = scopes("let v = vec4(1, 0, 0, 0) + vec(a, b)")
    assert s["vec4"] == s["vec"] == "support.function.builtin.reward"
    # A let may share a built-in's name: only the call is the built-in.
    line = "term t = norm(v) * norm"
    assert [scope for s, e, scope in tokenize(line) if line[s:e] == "norm"] == [
        "support.function.builtin.reward",
        "variable.other.reward",
    ]


SIGMOIDS = ["gaussian", "hyperbolic", "long_tail", "reciprocal", "cosine", "linear", "quadratic", "tanh_squared"]


@pytest.mark.parametrize("sigmoid", SIGMOIDS)
def test_tolerance_sigmoid_names(sigmoid: str) -> None:
    s = scopes(f"term t = tolerance(h, 1.2, inf, 0.6, {sigmoid}, 0.1)")
    assert s[sigmoid] == "constant.other.sigmoid.reward"


def documented_builtins() -> list[str]:
    """The functions of the reference's built-in table (docs/language.md)."""
    reference = (ROOT / "docs/language.md").read_text()
    table = reference.split("\n## Built-in functions\n", 1)[1].split("\n## ", 1)[0]
    names = re.findall(r"^\| `([a-z_][a-z0-9_]*)\(", table, re.MULTILINE)
    assert {"quat_rotate", "norm_smooth_abs2", "tolerance", "wrap_angle"} <= set(names)
    return [*sorted(set(names) - {"vecN"}), "vec4", "vec78"]


@pytest.mark.parametrize("name", documented_builtins())
def test_every_documented_builtin_gets_the_builtin_scope(name: str) -> None:
    assert scopes(f"let y = {name}(x)")[name] == "support.function.builtin.reward"
