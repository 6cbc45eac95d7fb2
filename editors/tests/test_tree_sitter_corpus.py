"""The grammar's corpus (editors/tree-sitter-reward/test/corpus) on both parsers, ABI 15 and ABI 14.

``tree_sitter_corpus`` runs it as ``tree-sitter test`` does, on the ABI 15
parser of ``src/`` (target/tree-sitter/reward.so) and the ABI 14 one that
Neovim 0.7 loads (target/tree-sitter/nvim/parser/reward.so), both compiled
by gcc (``make test-editors``), with PyPI's ``tree-sitter``; the
``:error`` cases on ABI 15 only (ABI 14 has no reserved words). The
runner itself is checked on cases made to fail: a corrupted expectation, a
wrong field name, an ``:error`` case without an error.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from tree_sitter import Parser, Query

from tree_sitter_corpus import Case, check, load_language, normalize, pretty, read_corpus, read_file, strip_fields

ROOT = Path(__file__).resolve().parents[2]
GRAMMAR = ROOT / "editors/tree-sitter-reward"
CORPUS = GRAMMAR / "test/corpus"
LIBRARIES = {
    "abi15": Path(os.environ.get("REWARD_TREE_SITTER_LIB", ROOT / "target/tree-sitter/reward.so")),
    "abi14": Path(os.environ.get("NVIM_PARSER", ROOT / "target/tree-sitter/nvim/parser/reward.so")),
}
LANGUAGES = {abi: load_language(path.resolve()) for abi, path in LIBRARIES.items()}
PARSER = Parser(LANGUAGES["abi15"])
CASES = read_corpus(CORPUS)


def test_the_parsers_are_of_their_abi() -> None:
    assert {abi: language.abi_version for abi, language in LANGUAGES.items()} == {"abi15": 15, "abi14": 14}


def test_every_case_of_the_corpus_is_read() -> None:
    """Each case has two `=` lines and one `---` line (this corpus uses no suffixes)."""
    for path in sorted(CORPUS.iterdir()):
        lines = path.read_text().splitlines()
        equals = sum(1 for line in lines if set(line) == {"="} and len(line) >= 3)
        dashes = sum(1 for line in lines if set(line) == {"-"} and len(line) >= 3)
        read = [case for case in CASES if case.file == path.stem]
        assert equals == 2 * len(read) and dashes == len(read) and read, path.name


@pytest.mark.parametrize(
    ("abi", "case"),
    # ABI 14 has no reserved words, so the `:error` cases (keywords where a name goes, among others) are ABI 15's.
    [(abi, case) for abi in LIBRARIES for case in CASES if abi == "abi15" or not case.error],
    ids=lambda v: str(v),
)
def test_corpus(abi: str, case: Case) -> None:
    if case.skip:
        pytest.skip(":skip")
    failure = check(Parser(LANGUAGES[abi]), case)
    assert failure is None, failure


def test_abi_14_reserves_no_words() -> None:
    """What Neovim 0.7's parser lacks: a keyword where a name goes is no error there."""
    source = b"reward success\nterm t = x + then\n"
    assert Parser(LANGUAGES["abi15"]).parse(source).root_node.has_error
    assert str(Parser(LANGUAGES["abi14"]).parse(source).root_node) == (
        "(source_file (header name: (identifier)) (term_declaration name: (identifier)"
        " value: (binary_expression left: (identifier) right: (identifier))))"
    )


@pytest.mark.parametrize("query", sorted((GRAMMAR / "queries").rglob("*.scm")), ids=lambda p: p.name)
def test_every_query_compiles(query: Path) -> None:
    """As `tree-sitter test` checks the grammar's queries/."""
    Query(LANGUAGES["abi15"], query.read_text())


# ---- the runner on cases made to fail --------------------------------------------------------


def corpus_file(tmp_path: Path, text: str) -> list[Case]:
    path = tmp_path / "made.txt"
    path.write_text(text)
    return read_file(path)


def test_a_corrupted_expectation_fails_with_its_name_and_a_diff(tmp_path: Path) -> None:
    """`-x ^ 2`'s `(number)` made an `(identifier)` in a copy of expressions.txt."""
    text = (CORPUS / "expressions.txt").read_text()
    start = text.index("\nunary minus is looser than power\n")
    end = text.index("\n===", text.index("\n---", start))
    case = text[start:end]
    assert case.count("(number)") == 1
    cases = corpus_file(tmp_path, text[:start] + case.replace("(number)", "(identifier)") + text[end:])
    [corrupted] = [case for case in cases if case.name == "unary minus is looser than power"]
    failure = check(PARSER, corrupted)
    assert failure, "a corrupted expectation passed"
    report = failure.splitlines()
    assert report[0] == "made: unary minus is looser than power:"
    assert [line[0] + line[1:].strip() for line in report if line[:1] in ("+", "-")] == [
        "--- expected",
        "+++ actual",
        "-(identifier)))))",
        "+(number)))))",
    ]


def test_field_names_count_when_the_expectation_has_one(tmp_path: Path) -> None:
    def made(expected: str) -> Case:
        [case] = corpus_file(tmp_path, f"=====\nheader\n=====\n\nreward r\n\n---\n\n{expected}\n")
        return case

    assert check(PARSER, made("(source_file (header (identifier)))")) is None
    assert check(PARSER, made("(source_file (header name: (identifier)))")) is None
    wrong = check(PARSER, made("(source_file (header type: (identifier)))"))
    assert wrong and "-    type: (identifier)))" in wrong and "+    name: (identifier)))" in wrong
    # One field named: every field counts, so the one left out fails.
    assert check(PARSER, made("(source_file (header name: (identifier)) (let_declaration))")) is not None


def test_an_error_case_without_an_error_fails(tmp_path: Path) -> None:
    [case] = corpus_file(tmp_path, "===\nno error\n:error\n===\nreward r\n---\n")
    assert case.error and case.expected == ""
    failure = check(PARSER, case)
    assert failure and failure.startswith("made: no error: expected an error, got")


def test_a_case_without_an_expectation_fails(tmp_path: Path) -> None:
    [case] = corpus_file(tmp_path, "===\nnothing expected\n===\nreward r\n---\n")
    assert check(PARSER, case) is not None


def test_headers_dividers_and_attributes_are_read_as_the_cli_reads_them(tmp_path: Path) -> None:
    text = (
        "===|||\n"  # a suffix: every delimiter of the file must carry it
        "first\n"
        "  a long name\n"
        ":skip\n"
        ":error\n"
        "===|||\n"
        "\n"
        "reward r\n"
        "===\n"  # no suffix: part of the source
        "---\n"
        "---|||\n"
        "; a comment\n"
        "(source_file\n"
        "  (header (identifier)) )\n"
        "===|||\n"
        "second\n"
        ":platform(no-such-os)\n"
        "===|||\n"
        "reward r\n"
        "----|||\n"
        "(source_file)\n"
        "-------|||\n"  # the longest divider separates
        "(source_file (header (identifier)))\n"
    )
    first, second = corpus_file(tmp_path, text)
    assert first.name == "first\n  a long name" and first.skip and not first.error
    assert first.source == b"\nreward r\n===\n---"
    assert first.expected == "(source_file (header (identifier)))" and not first.has_fields
    assert second.name == "second" and second.skip  # not this platform
    assert second.source == b"reward r\n----|||\n(source_file)"
    assert second.expected == "(source_file (header (identifier)))"


def test_what_the_runner_does_not_support_is_refused(tmp_path: Path) -> None:
    for attribute in (":cst", ":language(other)"):
        with pytest.raises(ValueError, match="not supported"):
            corpus_file(tmp_path, f"===\nx\n{attribute}\n===\nreward r\n---\n(source_file)\n")
    with pytest.raises(ValueError, match="no `---` line"):
        corpus_file(tmp_path, "===\nx\n===\nreward r\n")


def test_normalize_strip_fields_and_pretty() -> None:
    assert normalize("(a\n  (b)\n\t(c) )\n") == ("(a (b) (c))", False)
    assert normalize("(a\n  f: (b))") == ("(a f: (b))", True)
    assert strip_fields('(a f: (b) g_2: (c (MISSING "x")))') == '(a (b) (c (MISSING "x")))'
    assert pretty('(a f: (b) (MISSING "then") (c (d)))') == [
        "(a",
        "  f: (b)",
        '  (MISSING "then")',
        "  (c",
        "    (d)))",
    ]
