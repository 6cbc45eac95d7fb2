"""The VS Code package (`make vsix`, editors/vsix.py): its structure, manifest and contents.

VS Code installs a `.vsix` that has `extension.vsixmanifest`, a
`[Content_Types].xml` covering every file, and `extension/package.json`
with the files it names. The grammar it carries must be the very file the
TextMate grammar's test runs (python/tests/test_textmate_grammar.py), and the
snippets must expand to text the compiler and the lexer accept.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path, PurePosixPath

import pytest
from pygments.token import Error

import rewardc
import textmate
import vsix
from rewardc.lexer import RewardLexer

ROOT = Path(__file__).resolve().parents[2]
VSX = "{http://schemas.microsoft.com/developer/vsx-schema/2011}"
OPC = "{http://schemas.openxmlformats.org/package/2006/content-types}"
PACKAGE = json.loads((vsix.EXTENSION / "package.json").read_text())


@pytest.fixture(scope="module")
def package(tmp_path_factory: pytest.TempPathFactory) -> zipfile.ZipFile:
    path = vsix.build(tmp_path_factory.mktemp("vsix"))
    assert path.name == f"rewardc-{PACKAGE['version']}.vsix"
    return zipfile.ZipFile(path)


def test_the_package_holds_the_manifest_and_the_declarative_extension(package: zipfile.ZipFile) -> None:
    assert package.testzip() is None
    assert set(package.namelist()) == {
        "[Content_Types].xml",
        "extension.vsixmanifest",
        "extension/package.json",
        "extension/language-configuration.json",
        "extension/syntaxes/reward.tmLanguage.json",
        "extension/snippets/reward.json",
    }
    assert package.read("extension/package.json") == (vsix.EXTENSION / "package.json").read_bytes()


def test_the_manifest_names_the_package(package: zipfile.ZipFile) -> None:
    root = ET.fromstring(package.read("extension.vsixmanifest"))
    assert root.tag == f"{VSX}PackageManifest" and root.get("Version") == "2.0.0"
    identity = root.find(f"{VSX}Metadata/{VSX}Identity")
    assert identity is not None
    assert (identity.get("Id"), identity.get("Publisher"), identity.get("Version")) == (
        PACKAGE["name"],
        PACKAGE["publisher"],
        PACKAGE["version"],
    )
    assert root.findtext(f"{VSX}Metadata/{VSX}DisplayName") == PACKAGE["displayName"]
    assert root.findtext(f"{VSX}Metadata/{VSX}Description") == PACKAGE["description"]
    props = {p.get("Id"): p.get("Value") for p in root.iterfind(f"{VSX}Metadata/{VSX}Properties/{VSX}Property")}
    assert props["Microsoft.VisualStudio.Code.Engine"] == PACKAGE["engines"]["vscode"] == "^1.85.0"
    targets = [t.get("Id") for t in root.iterfind(f"{VSX}Installation/{VSX}InstallationTarget")]
    assert targets == ["Microsoft.VisualStudio.Code"]
    assets = {a.get("Type"): a.get("Path") for a in root.iterfind(f"{VSX}Assets/{VSX}Asset")}
    assert assets == {"Microsoft.VisualStudio.Code.Manifest": "extension/package.json"}


def test_every_file_has_a_content_type(package: zipfile.ZipFile) -> None:
    root = ET.fromstring(package.read("[Content_Types].xml"))
    assert root.tag == f"{OPC}Types"
    types = {d.get("Extension"): d.get("ContentType") for d in root.iterfind(f"{OPC}Default")}
    assert types[".json"] == "application/json" and types[".vsixmanifest"] == "text/xml"
    for name in package.namelist():
        if name != "[Content_Types].xml":
            assert PurePosixPath(name).suffix in types, name


def test_every_file_package_json_names_is_in_the_package(package: zipfile.ZipFile) -> None:
    contributes = PACKAGE["contributes"]
    named = [lang["configuration"] for lang in contributes["languages"]]
    named += [g["path"] for g in contributes["grammars"]] + [s["path"] for s in contributes["snippets"]]
    for name in named:
        assert f"extension/{name.removeprefix('./')}" in package.namelist(), name
    assert [lang["extensions"] for lang in contributes["languages"]] == [[".reward"]]


def test_the_grammar_is_the_one_the_textmate_test_runs(package: zipfile.ZipFile) -> None:
    (grammar,) = PACKAGE["contributes"]["grammars"]
    assert package.read(f"extension/{grammar['path'].removeprefix('./')}") == textmate.GRAMMAR_PATH.read_bytes()
    assert json.loads(textmate.GRAMMAR_PATH.read_text())["scopeName"] == grammar["scopeName"]


def test_the_language_configuration_has_comments_and_brackets(package: zipfile.ZipFile) -> None:
    config = json.loads(package.read("extension/language-configuration.json"))
    assert config["comments"] == {"lineComment": "#"}
    assert ["(", ")"] in config["brackets"] and ["[", "]"] in config["brackets"]


def expand(body: list[str]) -> str:
    """A snippet's text with each placeholder at its default (a choice at its first option)."""
    text = "\n".join(body)
    text = re.sub(r"\$\{\d+\|([^,|]*)[^|]*\|\}", r"\1", text)
    text = re.sub(r"\$\{\d+:([^}]*)\}", r"\1", text)
    return re.sub(r"\$\d+", "", text)


SNIPPETS = json.loads((vsix.EXTENSION / "snippets/reward.json").read_text())


@pytest.mark.parametrize("name", list(SNIPPETS))
def test_each_snippet_expands_to_valid_text(name: str) -> None:
    snippet = SNIPPETS[name]
    assert snippet["prefix"] and snippet["description"]
    text = expand(snippet["body"])
    assert "$" not in text, text
    assert not [v for t, v in RewardLexer().get_tokens(text) if t in Error], text
    if text.startswith("reward "):
        # A whole file: the compiler accepts it.
        assert rewardc.loads(text).term_names == ["sparse"]


def test_the_command_line_builds_it(tmp_path: Path) -> None:
    out = subprocess.run(
        [sys.executable, str(ROOT / "editors/vsix.py"), "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        check=True,
    )
    path = Path(out.stdout.strip())
    assert path.parent == tmp_path and zipfile.is_zipfile(path)
    # The same sources give the same bytes.
    assert path.read_bytes() == vsix.build(tmp_path / "again").read_bytes()


def test_a_main_that_was_not_built_is_an_error(tmp_path: Path) -> None:
    for f in vsix.extension_files(PACKAGE):
        (tmp_path / f).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / f).write_bytes((vsix.EXTENSION / f).read_bytes())
    (tmp_path / "package.json").write_text(json.dumps({**PACKAGE, "main": "./out/extension.js"}))
    with pytest.raises(FileNotFoundError, match=r"out/extension\.js"):
        vsix.build(tmp_path / "out-dir", tmp_path)
    (tmp_path / "out").mkdir()
    (tmp_path / "out/extension.js").write_text("exports.activate = () => {};\n")
    with zipfile.ZipFile(vsix.build(tmp_path / "out-dir", tmp_path)) as z:
        assert "extension/out/extension.js" in z.namelist()
        assert b'Extension=".js"' in z.read("[Content_Types].xml")
