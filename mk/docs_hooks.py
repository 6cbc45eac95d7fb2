"""MkDocs hooks of the documentation site (mkdocs.yml): what is added to docs/ at build time.

- ``site_url`` is ``rewardc_diagnostics::DOCS_URL``, read from the registry's
  source, so the site, ``rewardc explain`` and the language server's code
  links name one address;
- one page per diagnostic code, ``codes/CODE.md``, from the explanation pages
  the binary carries (``crates/rewardc-diagnostics/errors/CODE.md``, the lint
  pages among them generated from each lint's doc comment), and their index
  ``codes/index.md`` from the registry (``codes.rs``);
- the home page, ``index.md``, from README.md;
- ``backends.md`` in the navigation when docs/ has it.

The pages link repository files as the repository shows them (``../rewards/x.reward``
from docs/). On the site such a link goes to the page generated from that
file (an explanation page, README.md, a docs page) or to a copy of the file
under ``repo/``; a link to a folder keeps its text without the link. A link
to a file that does not exist is left alone, so ``mkdocs build --strict``
fails on it.
"""

from __future__ import annotations

import posixpath
import re
from pathlib import Path, PurePosixPath
from typing import Any

from mkdocs.config.defaults import MkDocsConfig
from mkdocs.structure.files import File, Files
from mkdocs.structure.pages import Page

ROOT = Path(__file__).resolve().parents[1]
ERRORS = PurePosixPath("crates/rewardc-diagnostics/errors")
REGISTRY = ROOT / "crates/rewardc-diagnostics/src/codes.rs"

#: One registry line: `Variant = "E0003", "unknown-name", Error, "summary";`.
ENTRY = re.compile(r'^\s*\w+ = "([EW]\d{4})", "([a-z0-9-]+)", (\w+), "((?:[^"\\]|\\.)*)";\s*$', re.M)
#: An inline link or image: `[text](target)` or `[text](target "title")`.
LINK = re.compile(r'(!?\[(?:[^\]\\]|\\.)*\])\(([^)\s]+)((?:\s+"[^"]*")?)\)')
FENCE = re.compile(r"^\s*(```|~~~)")


def docs_url() -> str:
    m = re.search(r'pub const DOCS_URL: &str = "([^"]+)";', REGISTRY.read_text())
    if not m:
        raise RuntimeError(f"{REGISTRY}: no DOCS_URL")
    return m.group(1)


def registry() -> list[tuple[str, str, str, str]]:
    """(code, name, severity, summary) of every registered code, in order."""
    entries = ENTRY.findall(REGISTRY.read_text())
    if len(entries) < 40:
        raise RuntimeError(f"{REGISTRY}: read only {len(entries)} codes")
    return entries


def code_index() -> str:
    rows = [f"| [{c}]({c}.md) | `{n}` | {s.lower()} | {summary} |" for c, n, s, summary in registry()]
    return (
        "# Diagnostic codes\n\n"
        "Every error (`E`) and lint (`W`) rewardc reports has a stable code and a page here, "
        "the page `rewardc explain CODE` prints. Lints are warnings or notes: `rewardc check` "
        "fails on errors, and on warnings with `--deny-warnings`; the [lints page](../../../docs/lints.md) "
        "says how to configure and suppress them.\n\n"
        f"`rewardc explain CODE` ends with the page's address here, `{docs_url()}codes/CODE.html`, "
        "and the language server links it from each diagnostic's code (`DOCS_URL` in "
        "`crates/rewardc-diagnostics/src/codes.rs` is that address, in one place; the site is to be "
        "published there). `make docs` builds this site from the repository's `docs/` into `site/`; "
        "to read it locally, serve that folder with `python3 -m http.server -d site` and open "
        "<http://localhost:8000/>.\n\n"
        "| Code | Name | Severity | Reports |\n|---|---|---|---|\n" + "\n".join(rows) + "\n"
    )


#: Site page (src_uri) -> the repository file its links are relative to.
ORIGINS: dict[str, PurePosixPath] = {}
#: Site path of a repository path, for the files and folders the site shows.
COPIES: dict[PurePosixPath, str] = {}


def site_path(target: PurePosixPath, docs: set[str]) -> str | None:
    """Where the site shows the repository path ``target``: a page, a copy, or None (a folder)."""
    text = str(target)
    if text == "README.md" or text == "docs":
        return "index.md"
    if target.parent == ERRORS and target.suffix == ".md":
        return f"codes/{target.name}"
    if target == ERRORS:
        return "codes/index.md"
    if text.startswith("docs/") and text[5:] in docs:
        return text[5:]
    path = ROOT / text
    if path.is_file():
        return COPIES.setdefault(target, f"repo/{text}")
    if path.is_dir():
        return None
    return ""  # not in the repository: left for the link check to report


def rewrite(markdown: str, origin: PurePosixPath, page_uri: str, docs: set[str]) -> str:
    """``markdown`` (from repository file ``origin``) with its repository links pointed at the site."""

    def one(m: re.Match[str]) -> str:
        text, target, title = m.group(1), m.group(2), m.group(3)
        if re.match(r"^[a-z][a-z0-9+.-]*:", target) or target.startswith(("#", "/")):
            return m.group(0)
        path, _, anchor = target.partition("#")
        resolved = PurePosixPath(posixpath.normpath(posixpath.join(str(origin.parent), path)))
        if str(resolved).startswith(".."):
            return m.group(0)
        where = site_path(resolved, docs)
        if where == "":
            return m.group(0)
        if where is None:
            return text[2:-1] if text.startswith("!") else text[1:-1]
        rel = posixpath.relpath(where, posixpath.dirname(page_uri) or ".")
        return f"{text}({rel}{'#' + anchor if anchor else ''}{title})"

    out, fenced = [], False
    for line in markdown.splitlines(keepends=True):
        if FENCE.match(line):
            fenced = not fenced
            out.append(line)
        else:
            out.append(line if fenced else LINK.sub(one, line))
    return "".join(out)


def on_config(config: MkDocsConfig) -> MkDocsConfig:
    config.site_url = docs_url()
    if (Path(config.docs_dir) / "backends.md").is_file():
        nav = config.nav
        assert isinstance(nav, list)
        after = next(i for i, item in enumerate(nav) if isinstance(item, dict) and "Python API" in item)
        nav.insert(after + 1, {"Backends": "backends.md"})
    return config


def on_files(files: Files, config: MkDocsConfig) -> Files:
    ORIGINS.clear()
    COPIES.clear()
    docs = {f.src_uri for f in files}
    for f in files.documentation_pages():
        ORIGINS[f.src_uri] = PurePosixPath("docs") / f.src_uri
    generated: dict[str, tuple[str, PurePosixPath]] = {
        "index.md": ((ROOT / "README.md").read_text(), PurePosixPath("README.md")),
        "codes/index.md": (code_index(), ERRORS / "index.md"),
    }
    for code, *_ in registry():
        page = ERRORS / f"{code}.md"
        generated[f"codes/{code}.md"] = ((ROOT / page).read_text(), page)
    for uri, (content, origin) in generated.items():
        ORIGINS[uri] = origin
        files.append(File.generated(config, uri, content=content))
    # Register the copies every page's links need before the pages are read.
    for uri, origin in ORIGINS.items():
        rewrite((ROOT / origin).read_text() if (ROOT / origin).is_file() else "", origin, uri, docs)
    for target, uri in COPIES.items():
        files.append(File.generated(config, uri, abs_src_path=str(ROOT / target)))
    return files


def on_page_markdown(markdown: str, page: Page, config: MkDocsConfig, files: Files, **_: Any) -> str:
    origin = ORIGINS.get(page.file.src_uri)
    if origin is None:
        return markdown
    return rewrite(markdown, origin, page.file.src_uri, {f.src_uri for f in files})
