"""The tree-sitter grammar of editors/tree-sitter-reward against the compiler.

The parser is the committed ``src/parser.c`` compiled by gcc (``make
test-editors`` builds it into target/tree-sitter/reward.so, or set
``REWARD_TREE_SITTER_LIB``) and run by PyPI's ``tree-sitter`` bindings. The
tests check that it accepts every ``.reward`` file the project ships and
every program the compiler's parser accepts (tests/ui), rejects every file
whose expected diagnostic is a syntax error, that the committed parsers
(ABI 15 and 14) are what ``make tree-sitter-generate`` made of this
grammar.js (the sums it records) and agree, and that the grammar's
keywords and the highlight query's lists of types, built-ins, sigmoids,
sources and constants are the compiler's: the pest grammar, the built-in
registry (as ``rewardc lsp`` offers it), the IR's sigmoids and types and the
checker's sources.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import subprocess
from collections.abc import Iterator
from pathlib import Path

import pytest
from tree_sitter import Node, Parser, Query, QueryCursor

from render import Server
from tree_sitter_corpus import load_language

ROOT = Path(__file__).resolve().parents[2]
GRAMMAR = ROOT / "editors/tree-sitter-reward"
HIGHLIGHTS = GRAMMAR / "queries/highlights.scm"
LIBRARY = Path(os.environ.get("REWARD_TREE_SITTER_LIB", ROOT / "target/tree-sitter/reward.so")).resolve()
REWARDC = Path(os.environ.get("REWARDC", ROOT / "target/release/rewardc")).resolve()
#: The committed ABI 14 parser (abi14/parser.c), as ``make test-editors`` builds it for Neovim 0.7.
ABI14_LIBRARY = Path(os.environ.get("NVIM_PARSER", ROOT / "target/tree-sitter/nvim/parser/reward.so")).resolve()


LANGUAGE = load_language(LIBRARY)
PARSER = Parser(LANGUAGE)


def parse(source: bytes) -> Node:
    return PARSER.parse(source).root_node


def problems(node: Node) -> Iterator[str]:
    """Every ERROR and MISSING node below ``node``, as `line:column kind`."""
    if node.is_error or node.is_missing:
        row, column = node.start_point
        yield f"{row + 1}:{column + 1} {'MISSING ' + node.type if node.is_missing else 'ERROR'}"
    if node.has_error:
        for child in node.children:
            yield from problems(child)


def relative(path: Path) -> str:
    return str(path.relative_to(ROOT))


def shipped_files() -> list[Path]:
    """The rewards (rewards/, the studies'), the examples and the valid programs of tests/ui."""
    files = [
        p
        for top in ("rewards", "studies", "examples", "tests/ui/valid")
        for p in sorted((ROOT / top).rglob("*.reward"))
    ]
    assert len(files) > 80
    return files


def documented_programs() -> list[tuple[str, str]]:
    """The ```reward blocks of the documentation, as (where, text); a block of declarations
    without a header (a fragment) gets one."""
    found = []
    for page in sorted((ROOT / "docs").glob("*.md")):
        for n, block in enumerate(re.findall(r"^```reward\n(.*?)^```", page.read_text(), re.M | re.S)):
            code = [line for line in block.splitlines() if line.strip() and not line.lstrip().startswith("#")]
            if code and not re.match(r"reward\b", code[0]):
                block = "reward fragment\n" + block
            found.append((f"{page.name}#{n + 1}", block))
    assert len(found) > 10
    return found


def expected_code(path: Path) -> str:
    """The code of the first diagnostic a tests/ui/invalid file expects (its .stderr)."""
    first = path.with_suffix(".stderr").read_text().splitlines()[0]
    m = re.match(r"error\[(E\d{4})\]", first)
    assert m, f"{path.name}: {first}"
    return m.group(1)


def compiler_parses(path: Path) -> bool:
    """Whether the compiler's parser accepts the file (`rewardc fmt` formats only what parses): an E0001
    may be the checker's, as for `v.w` on a vector (a member, in the grammar, that is not a machine's stage)."""
    return subprocess.run([str(REWARDC), "fmt", "-"], input=path.read_bytes(), capture_output=True).returncode == 0


INVALID = sorted((ROOT / "tests/ui/invalid").glob("*.reward"))
#: The parser's diagnostics: a syntax error, and its two limits (nesting, `if`s per declaration).
SYNTAX, LIMITS = {"E0001"}, {"E0015", "E0024"}
#: The syntax errors the checker reports, past the compiler's parser (E0001 but parsed).
CHECKED_SYNTAX = [p for p in INVALID if expected_code(p) in SYNTAX and compiler_parses(p)]
#: Not valid UTF-8: the compiler rejects the bytes before parsing (tree-sitter reads them anyway).
UTF8 = "E0014"


@pytest.mark.parametrize("path", shipped_files(), ids=relative)
def test_every_shipped_file_parses_without_errors(path: Path) -> None:
    found = list(problems(parse(path.read_bytes())))
    assert not found, found


@pytest.mark.parametrize(("where", "text"), documented_programs(), ids=lambda v: v if "\n" not in v else "")
def test_every_documented_program_parses_without_errors(where: str, text: str) -> None:
    found = list(problems(parse(text.encode())))
    assert not found, f"{where}: {found}"


@pytest.mark.parametrize(
    "path", [p for p in INVALID if expected_code(p) in SYNTAX and p not in CHECKED_SYNTAX], ids=relative
)
def test_a_syntax_error_is_an_error(path: Path) -> None:
    assert parse(path.read_bytes()).has_error


@pytest.mark.parametrize(
    "path", [p for p in INVALID if expected_code(p) not in SYNTAX | LIMITS | {UTF8}] + CHECKED_SYNTAX, ids=relative
)
def test_what_the_compiler_parses_tree_sitter_parses(path: Path) -> None:
    """Every other invalid file got past the compiler's parser (its error is the checker's),
    so the grammar must accept it too."""
    found = list(problems(parse(path.read_bytes())))
    assert not found, f"{expected_code(path)}: {found}"


def test_the_limits_are_not_grammar() -> None:
    """The compiler checks its limits before it parses, so a file over a limit says nothing about
    its syntax; those over the nesting limit are well formed, and the grammar accepts them."""
    nested = [p for p in INVALID if expected_code(p) == "E0015"]
    assert len(nested) >= 4
    assert all(not parse(p.read_bytes()).has_error for p in nested)
    # Its 1,025 `if`s have no `else`: a syntax error too, found after the limit.
    assert parse((ROOT / "tests/ui/invalid/too_many_ifs.reward").read_bytes()).has_error


def recorded_sums() -> dict[str, str]:
    """generated.sha256: the sha256 of grammar.js and of each generated file, by path."""
    lines = (GRAMMAR / "generated.sha256").read_text().splitlines()
    return {path: digest for digest, path in (line.split("  ", 1) for line in lines if not line.startswith("#"))}


def test_the_committed_parsers_are_generated_from_this_grammar_js() -> None:
    """`make tree-sitter-generate` writes both parsers and generated.sha256; a grammar.js edited
    since, or a generated file edited by hand, fails here (`make check-grammar` regenerates)."""
    sums = recorded_sums()
    assert "grammar.js" in sums and "src/parser.c" in sums and "abi14/parser.c" in sums
    stale = [
        path for path, digest in sums.items() if hashlib.sha256((GRAMMAR / path).read_bytes()).hexdigest() != digest
    ]
    assert not stale, f"{stale} changed since `make tree-sitter-generate`: run it"
    generated = {
        str(p.relative_to(GRAMMAR)) for top in ("src", "abi14") for p in (GRAMMAR / top).rglob("*") if p.is_file()
    }
    assert generated == set(sums) - {"grammar.js"}, "every generated file, and only those, has its sum"


def test_the_sums_name_the_cli_the_makefile_installs() -> None:
    version = re.search(r"^TREE_SITTER_CLI_VERSION := (\S+)$", (ROOT / "mk/editors.mk").read_text(), re.M)
    header = (GRAMMAR / "generated.sha256").read_text().splitlines()[0]
    assert version and f"(tree-sitter-cli {version.group(1)})" in header, header


def test_the_abi_14_parser_is_the_same_grammar() -> None:
    """Neovim 0.7's parser (ABI 14) makes the same tree as the ABI 15 one of every shipped file."""
    abi14 = Parser(load_language(ABI14_LIBRARY))
    for path in shipped_files():
        source = path.read_bytes()
        assert str(abi14.parse(source).root_node) == str(parse(source)), relative(path)


# ---- the grammar's words against the pest grammar ---------------------------------------------

PEST = (ROOT / "crates/rewardc-syntax/src/reward.pest").read_text()


def pest_rule(name: str) -> str:
    m = re.search(rf"^{name}\s*=\s*[_@$!]?\{{(.*?)\}}\s*$", PEST, re.M | re.S)
    assert m, name
    return m.group(1)


def pest_words(rule: str) -> list[str]:
    return re.findall(r'"([A-Za-z_]+)"', pest_rule(rule))


def pest_keywords() -> list[str]:
    """The reserved words: pest's `keyword` rule (which lists every `kw_` rule but the contextual ones)."""
    reserved = pest_words("keyword")
    kw_rules = re.findall(r"^kw_(\w+)\s*=", PEST, re.M)
    assert set(reserved) <= set(kw_rules), "the pest grammar's keyword and kw_ rules disagree"
    return reserved


def pest_contextual() -> list[str]:
    """The `kw_` rules that are not reserved (`prev`, `state`, `init`, ...): keywords only where they stand."""
    reserved = set(pest_keywords())
    contextual = [w for w in re.findall(r"^kw_(\w+)\s*=", PEST, re.M) if w not in reserved]
    assert "prev" in contextual and "state" in contextual
    return contextual


GRAMMAR_JSON = json.loads((GRAMMAR / "src/grammar.json").read_text())


def grammar_strings(rule: object) -> Iterator[str]:
    if isinstance(rule, dict):
        if rule.get("type") == "STRING":
            yield rule["value"]
        for value in rule.values():
            yield from grammar_strings(value)
    elif isinstance(rule, list):
        for value in rule:
            yield from grammar_strings(value)


def test_the_reserved_words_are_the_pest_keywords() -> None:
    reserved = list(grammar_strings(GRAMMAR_JSON["reserved"]["global"]))
    assert reserved == pest_keywords()
    assert list(grammar_strings(GRAMMAR_JSON["reserved"]["declared_name"])) == []


def test_every_word_of_the_grammar_is_a_word_of_the_pest_grammar() -> None:
    """Words in the grammar: the keywords, the contextual ones (`prev`, `state`, ...) and the axes `x`, `y`, `z`."""
    ours = {s for s in grammar_strings(GRAMMAR_JSON["rules"]) if re.fullmatch(r"[A-Za-z_]+", s)}
    theirs = set(pest_keywords()) | set(pest_contextual()) | set(pest_words("axis"))
    assert ours == theirs


# ---- the highlight query against the compiler's registries -----------------------------------

HIGHLIGHT_TEXT = HIGHLIGHTS.read_text()


def any_of(capture: str, near: str) -> list[str]:
    """The names of the `#any-of? @capture` predicate of the pattern that mentions ``near``."""
    for pattern in re.split(r"\n\n", HIGHLIGHT_TEXT):
        m = re.search(rf"\(#any-of\? @{re.escape(capture)}((?:\s+\"[^\"]*\")+)\)", pattern)
        if near in pattern and m:
            return re.findall(r'"([^"]*)"', m.group(1))
    raise AssertionError(f"no #any-of? @{capture} pattern mentions {near}")


@pytest.fixture(scope="module")
def registry_builtins() -> list[str]:
    """The built-in functions as `rewardc lsp` completes them: the checker's registry."""
    server = Server([str(REWARDC), "lsp"])
    server.send("initialize", {"processId": None, "rootUri": None, "capabilities": {}}, request=True)
    server.wait(lambda m: m.get("id") == 1)
    server.send("initialized", {})
    uri = "file:///registry.reward"
    item = {"uri": uri, "languageId": "reward", "version": 1, "text": "reward r\nterm t = 0\n"}
    server.send("textDocument/didOpen", {"textDocument": item})
    position = {"textDocument": {"uri": uri}, "position": {"line": 1, "character": 9}}
    request = server.send("textDocument/completion", position, request=True)
    items = server.wait(lambda m: m.get("id") == request)["result"]
    server.close()
    function_kind = 3
    names = list(dict.fromkeys(i["label"] for i in items if i.get("kind") == function_kind))
    assert {"abs", "tolerance", "vecN", "quat_rotate"} <= set(names)
    return names


def test_the_builtins_are_the_registry(registry_builtins: list[str]) -> None:
    listed = any_of("function.builtin", '"abs"')
    assert listed == [n for n in registry_builtins if n != "vecN"]
    assert "vecN" in registry_builtins


def test_the_sigmoids_are_the_ir_sigmoids() -> None:
    ir = (ROOT / "crates/rewardc-ir/src/lib.rs").read_text()
    names = re.findall(r'Sigmoid::\w+ => "(\w+)"', ir)
    assert len(names) == 8
    assert any_of("constant.builtin", "tolerance") == names


@pytest.mark.parametrize("shape", ["{}", "{}[0:3]", "{}.x", "prev.{}", "prev.{}[0:3]"])
def test_every_checker_source_is_highlighted_as_one(shape: str) -> None:
    checker = (ROOT / "crates/rewardc-check/src/sources.rs").read_text()
    bases = re.findall(r'"(\w+)"', checker.split("const BASES", 1)[1].split("];", 1)[0])
    assert "achieved_goal" in bases
    for base in bases:
        c = captures(f"reward r\ninput v: vec3 from {shape.format(base)}\n")
        assert c[base] == ["variable.builtin"], (base, c)


def test_the_types_are_the_ir_types() -> None:
    ir = (ROOT / "crates/rewardc-ir/src/lib.rs").read_text()
    parse_fn = ir.split("pub fn parse(text: &str) -> Option<Type>", 1)[1].split("\n    }\n", 1)[0]
    named = re.findall(r'"(\w+)" => Some\(Type::', parse_fn)
    assert named == ["scalar", "bool"] and 'strip_prefix("vec")' in parse_fn
    assert any_of("type.builtin", '"scalar"') == named
    others = re.search(r'\(#not-match\? @type "([^"]*)"\)', HIGHLIGHT_TEXT)
    assert others and others.group(1) == f"^({'|'.join(named)}|vec([1-9][0-9]*)?)$"


def test_the_constants_are_the_predeclared_names() -> None:
    lower = (ROOT / "crates/rewardc-check/src/lower/mod.rs").read_text()
    body = lower.split("fn predeclared(name: &str)", 1)[1].split("\n}\n", 1)[0]
    assert any_of("constant.builtin", '"pi"') == re.findall(r'"(\w+)" =>', body)


def test_every_keyword_is_highlighted() -> None:
    for word in pest_keywords() + [w for w in pest_contextual() if w != "prev"]:
        assert f'"{word}"' in HIGHLIGHT_TEXT or f"({word})" in HIGHLIGHT_TEXT, word


def test_the_neovim_plugin_carries_the_same_highlights() -> None:
    copy = ROOT / "editors/nvim/queries/reward/highlights.scm"
    assert copy.read_text() == HIGHLIGHT_TEXT, "copy editors/tree-sitter-reward/queries/highlights.scm"


# ---- the highlight query applied --------------------------------------------------------------

QUERY = Query(LANGUAGE, HIGHLIGHT_TEXT)


def captures(text: str) -> dict[str, list[str]]:
    """The text of each captured node, with its capture names (each once, in pattern order)."""
    source = text.encode()
    found: dict[str, list[str]] = {}
    for _, match in QueryCursor(QUERY).matches(parse(source)):
        for name, nodes in match.items():
            if name.startswith("_"):
                continue
            for node in nodes:
                names = found.setdefault(source[node.start_byte : node.end_byte].decode(), [])
                if name not in names:
                    names.append(name)
    return found


def test_each_kind_of_token_gets_its_capture() -> None:
    text = (
        "reward axes  # the name\n"
        "input grip: vec3 in vec3(1, 0, 0) .. inf from prev.observation[0:3]\n"
        "input done: bool from info.is_success\n"
        "param threshold = 0.05\n"
        "let d = dist(grip, grip).x\n"
        "success not done and d < threshold or false\n"
        "term t = if success then tolerance(d, 0, pi, 0.1, long_tail, 0.1) else -1\n"
    )
    c = captures(text)
    assert c["reward"] == c["input"] == c["param"] == c["let"] == c["term"] == ["keyword"]
    assert c["if"] == c["then"] == c["else"] == ["keyword.conditional"]
    assert c["not"] == c["and"] == c["or"] == ["keyword.operator"]
    assert c["axes"] == ["type"] and c["# the name"] == ["comment"]
    assert c["vec3"] == ["type.builtin", "function.builtin"]  # the type, then the call
    assert c["prev"] == c["observation"] == c["info"] == ["variable.builtin"]
    assert c["is_success"] == ["property"] and c["x"] == ["property"]
    assert c["threshold"] == ["constant"] and c["grip"] == ["variable"] and c["d"] == ["variable"]
    assert c["dist"] == c["tolerance"] == ["function.builtin"]
    assert c["long_tail"] == c["pi"] == c["inf"] == ["constant.builtin"]
    assert c["success"] == ["keyword", "constant.builtin"]  # the declaration, then the value
    assert c["false"] == ["boolean"] and c["0.05"] == ["number"] and c["3"] == ["number"]


def test_no_node_gets_two_captures_in_the_shipped_files() -> None:
    """The patterns do not overlap, so first-match (Helix) and last-match (Neovim) editors agree."""
    for path in shipped_files():
        source = path.read_bytes()
        seen: dict[tuple[int, int], str] = {}
        for _, match in QueryCursor(QUERY).matches(parse(source)):
            for name, nodes in match.items():
                if name.startswith("_"):
                    continue
                for node in nodes:
                    key = (node.start_byte, node.end_byte)
                    assert seen.setdefault(key, name) == name, f"{relative(path)}: {node} is {seen[key]} and {name}"


@pytest.mark.parametrize("name", ["vec4", "vec78", "vec"])
def test_vector_constructors_are_builtins(name: str) -> None:
    assert captures(f"reward r\nlet y = {name}(x)\n")[name] == ["function.builtin"]


def test_a_name_that_is_not_a_builtin_is_not_highlighted_as_one() -> None:
    c = captures("reward r\nlet y = nrom(x) + vec0(x)\ninput w: vecx\n")
    assert "nrom" not in c and "vec0" not in c and c["vecx"] == ["type"]
