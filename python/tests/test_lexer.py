"""The Pygments lexer (rewardc.lexer) over every shipped `.reward` file, and its word lists.

The word lists are written out in the lexer (it imports nothing from the
compiler); these tests hold them equal to the sources of truth: the pest
grammar's keywords and declarations, the checker's built-in registry, its
sources, its predeclared constants and the types its message lists, and the
IR's sigmoid names. Adding a keyword or a built-in without updating the lexer
fails here.
"""

import re
import subprocess
import sys
from importlib.metadata import entry_points
from pathlib import Path

import pytest
from pygments.lexers import get_lexer_by_name, get_lexer_for_filename
from pygments.token import Comment, Error, Keyword, Name, Number, Operator, _TokenType

from rewardc import lexer
from rewardc.lexer import RewardLexer

ROOT = Path(__file__).resolve().parents[2]
PEST = (ROOT / "crates/rewardc-syntax/src/reward.pest").read_text()
CHECK = ROOT / "crates/rewardc-check/src"


def shipped_files() -> list[Path]:
    files = [
        p
        for pattern in ("rewards/**/*.reward", "tests/ui/valid/**/*.reward", "examples/**/*.reward")
        for p in sorted(ROOT.glob(pattern))
    ]
    assert len(files) > 40
    return files


def tokens(text: str) -> list[tuple[_TokenType, str]]:
    return [(t, v) for t, v in RewardLexer().get_tokens(text) if v.strip()]


def kinds(text: str) -> dict[str, _TokenType]:
    """Each token's text and its type (the last one's, for a text that occurs twice)."""
    return {v: t for t, v in tokens(text)}


@pytest.mark.parametrize("path", shipped_files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_every_shipped_file_lexes_without_an_error_token(path: Path) -> None:
    text = path.read_text()
    out = list(RewardLexer().get_tokens(text))
    errors = [v for t, v in out if t in Error]
    assert not errors, f"{path.name}: Error tokens {errors[:5]}"
    # Pygments gives back the text it was given (plus a final newline).
    assert "".join(v for _, v in out).rstrip("\n") == text.rstrip("\n")


def test_text_outside_the_language_is_an_error_token() -> None:
    # The check above can fail: characters the grammar has no token for come out as `Error`.
    assert [v for t, v in RewardLexer().get_tokens("let a = b $ c @ d") if t in Error] == ["$", "@"]


def reward_blocks() -> list[tuple[str, str]]:
    """The fenced ```reward blocks of the docs and the explanation pages that are meant to parse."""
    pages = sorted((ROOT / "docs").glob("*.md")) + sorted((ROOT / "crates/rewardc-diagnostics/errors").glob("*.md"))
    out = []
    for page in pages:
        for n, block in enumerate(re.findall(r"^```reward\n(.*?)^```", page.read_text(), re.M | re.S)):
            out.append((f"{page.relative_to(ROOT)}#{n}", block))
    assert len(out) > 20
    return out


@pytest.mark.parametrize(("where", "block"), reward_blocks(), ids=[w for w, _ in reward_blocks()])
def test_every_reward_block_of_the_docs_lexes_without_an_error_token(where: str, block: str) -> None:
    errors = [v for t, v in RewardLexer().get_tokens(block) if t in Error]
    assert not errors, f"{where}: Error tokens {errors[:5]}"


def test_each_kind_of_token() -> None:
    got = kinds("reward axes\ninput grip: vec3 in -1.5e2 .. 2 from prev.observation[0:3]  # where\n")
    assert got["reward"] == Keyword.Declaration and got["axes"] == Name.Class
    assert got["input"] == Keyword.Declaration and got["grip"] == Name.Variable
    assert got["vec3"] == Keyword.Type
    assert got["1.5e2"] == Number.Float and got["2"] == Number.Integer
    assert got["prev"] == got["observation"] == Name.Builtin.Pseudo
    assert got["# where"] in Comment
    got = kinds(
        "success dist(a, g) < 0.05\nterm t = if success then -clamp(d, 0, 1) else tolerance(x, 0, inf, 0.1, gaussian)"
    )
    assert got["success"] == Name.Builtin.Pseudo  # the last one: the value inside the term
    assert tokens("success dist(a, g) < 0.05")[0] == (Keyword.Declaration, "success")
    assert got["clamp"] == got["tolerance"] == got["dist"] == Name.Builtin
    assert got["if"] == got["then"] == got["else"] == Keyword
    assert got["gaussian"] == got["inf"] == Name.Constant
    assert kinds("let j = q[7:12].x and not b")["x"] == Name.Attribute
    assert kinds("let j = a and not b")["not"] == Operator.Word
    assert kinds("input q: vec[15] from observation[0:15]")["vec"] == Keyword.Type
    assert kinds("let v = vec78(x)")["vec78"] == Name.Builtin
    # A let may share a built-in's name: only the call is the built-in.
    assert [t for t, v in tokens("term t = norm(v) * norm") if v == "norm"] == [Name.Builtin, Name]
    assert kinds("term t = my_fn(v)")["my_fn"] == Name.Function


# ---- the word lists against their sources of truth ----


def test_keywords_are_the_grammars() -> None:
    body = re.search(r"^keyword\s*=\s*@\{\s*\((.*?)\)\s*~\s*!ident_char", PEST, re.M | re.S)
    assert body
    assert set(lexer.KEYWORDS) == set(re.findall(r'"([a-z_]+)"', body.group(1)))
    # Every keyword the lexer knows is one the grammar has a `kw_` rule for, and the contextual ones besides.
    contextual = {*lexer.LINE_DECLARATIONS, *lexer.CONTEXTUAL, "prev"}
    assert set(re.findall(r"^kw_([a-z]+)\s*=", PEST, re.M)) == {*lexer.KEYWORDS, *contextual}


def test_declarations_are_the_grammars() -> None:
    decl = re.search(r"^decl\s*=\s*_\{(.*?)\}", PEST, re.M | re.S)
    assert decl
    words = set()
    for rule in re.findall(r"[a-z_]+", decl.group(1)):
        first = re.search(rf"^{rule}\s*=\s*\{{\s*kw_([a-z]+)", PEST, re.M)
        assert first, rule
        words.add(first.group(1))
    assert words == {*lexer.DECLARATIONS, "success", "state", "machine"}
    assert {"state", "machine"} <= set(lexer.LINE_DECLARATIONS)


def test_builtins_are_the_registrys() -> None:
    text = (CHECK / "builtins.rs").read_text()
    table = text.split("pub const BUILTINS: &[Builtin] = &[", 1)[1].split("\n];", 1)[0]
    names = set(re.findall(r'\bf\(\s*"([a-z_][a-z0-9_]*)"', table))
    assert {"abs", "tolerance", "norm_smooth_abs2", "quat_rotate", "vec"} <= names
    assert set(lexer.BUILTINS) == names
    assert len(lexer.BUILTINS) == len(set(lexer.BUILTINS))


def test_sources_are_the_checkers() -> None:
    text = (CHECK / "sources.rs").read_text()
    bases = re.search(r"const BASES: &\[&str\] = &\[(.*?)\];", text, re.S)
    assert bases
    assert set(lexer.SOURCES) == set(re.findall(r'"([a-z_]+)"', bases.group(1)))
    # The MuJoCo fields a source may name (rewardc_ir::MjField).
    ir = (ROOT / "crates/rewardc-ir/src/lib.rs").read_text()
    fields = set(re.findall(r'MjField::[A-Za-z]+ => "([a-z_]+)"', ir))
    assert {"qpos", "sensor", "site_xpos"} <= fields
    assert set(lexer.MUJOCO_SOURCES) == fields
    got = kinds("input h: scalar from qpos.hinge\ninput s: vec3 from sensor[0:3]")
    assert got["qpos"] == got["sensor"] == Name.Builtin.Pseudo and got["hinge"] == Name.Attribute


def test_constants_and_types_are_the_checkers() -> None:
    text = (CHECK / "lower/mod.rs").read_text()
    predeclared = re.search(r"fn predeclared\(.*?\n\}", text, re.S)
    assert predeclared
    assert set(lexer.CONSTANTS) == set(re.findall(r'"([a-z_]+)" =>', predeclared.group(0)))
    listed = re.search(r'"the types are ([^"]*)"', (CHECK / "lower/decls.rs").read_text())
    assert listed
    named = set(re.findall(r"`([a-z]+)`", listed.group(1)))
    assert named - {"vecN", "vec3"} == set(lexer.TYPES)


def test_sigmoids_are_the_irs() -> None:
    text = (ROOT / "crates/rewardc-ir/src/lib.rs").read_text()
    names = set(re.findall(r'Sigmoid::[A-Za-z]+ => "([a-z_]+)"', text))
    assert len(names) == 8
    assert set(lexer.SIGMOIDS) == names


# ---- registration ----


def test_the_entry_point_resolves_to_the_lexer() -> None:
    (ep,) = [ep for ep in entry_points(group="pygments.lexers") if ep.name == "reward"]
    assert ep.load() is RewardLexer
    assert type(get_lexer_by_name("reward")) is RewardLexer
    assert type(get_lexer_for_filename("x.reward")) is RewardLexer


def test_the_lexer_module_imports_nothing_of_the_compiler() -> None:
    # Loaded by path, outside the package: it needs Pygments only, not the native extension.
    code = (
        "import importlib.util, sys\n"
        f"spec = importlib.util.spec_from_file_location('reward_lexer', {str(ROOT / 'python/rewardc/lexer.py')!r})\n"
        "m = importlib.util.module_from_spec(spec); spec.loader.exec_module(m)\n"
        "assert not [n for n in sys.modules if n.startswith('rewardc')], sorted(sys.modules)\n"
        "print(len(list(m.RewardLexer().get_tokens('reward r'))))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert out.returncode == 0, out.stderr
