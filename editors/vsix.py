"""Builds the VS Code extension of editors/vscode/ as a ``.vsix``, without npm.

A ``.vsix`` is a zip (the Open Packaging Conventions layout ``vsce`` writes):
``extension.vsixmanifest`` (the package's identity, engine and assets),
``[Content_Types].xml`` (a MIME type for every file extension in the zip)
and the extension itself under ``extension/``. The declarative part of the
extension needs no JavaScript: ``package.json``, the TextMate grammar, the
language configuration and the snippets, each file named in
``contributes``. When the extension gets a language client (``main`` in
package.json, built where npm is reachable), that file is packaged too, and
a ``main`` that was not built is an error rather than a broken package.

    python editors/vsix.py --out target/vscode      # make vsix
    code --install-extension target/vscode/rewardc-0.1.0.vsix
"""

from __future__ import annotations

import argparse
import json
import zipfile
from pathlib import Path, PurePosixPath
from typing import Any
from xml.sax.saxutils import escape, quoteattr

EXTENSION = Path(__file__).resolve().parent / "vscode"

#: The MIME type of each file extension a package may hold (what vsce writes).
CONTENT_TYPES = {
    ".json": "application/json",
    ".vsixmanifest": "text/xml",
    ".md": "text/markdown",
    ".txt": "text/plain",
    ".js": "application/javascript",
    ".png": "image/png",
}

#: A fixed time for every entry, so the same sources give the same bytes.
STAMP = (2020, 1, 1, 0, 0, 0)


def extension_files(package: dict[str, Any], root: Path = EXTENSION) -> list[PurePosixPath]:
    """The files of the extension, relative to ``root``: package.json and everything it names."""
    named: list[str] = ["package.json"]
    contributes = package.get("contributes", {})
    named += [lang["configuration"] for lang in contributes.get("languages", []) if "configuration" in lang]
    named += [g["path"] for g in contributes.get("grammars", [])]
    named += [s["path"] for s in contributes.get("snippets", [])]
    if "main" in package:
        named.append(package["main"] if package["main"].endswith(".js") else package["main"] + ".js")
    named += [n for n in ("README.md", "CHANGELOG.md", "LICENSE.txt") if (root / n).is_file()]
    out: list[PurePosixPath] = []
    for name in named:
        path = PurePosixPath(name.removeprefix("./"))
        if path.is_absolute() or ".." in path.parts:
            raise ValueError(f"package.json names {name!r}, outside the extension")
        if not (root / path).is_file():
            raise FileNotFoundError(f"package.json names {name!r}, which {root} does not have (built yet?)")
        if path not in out:
            out.append(path)
    return out


def manifest(package: dict[str, Any]) -> str:
    """``extension.vsixmanifest`` for ``package`` (package.json)."""
    categories = ",".join(package.get("categories", []))
    tags = ",".join(
        [*package.get("keywords", []), *(lang["id"] for lang in package["contributes"].get("languages", []))]
    )
    properties = {
        "Microsoft.VisualStudio.Code.Engine": package["engines"]["vscode"],
        "Microsoft.VisualStudio.Code.ExtensionDependencies": ",".join(package.get("extensionDependencies", [])),
        "Microsoft.VisualStudio.Code.ExtensionPack": ",".join(package.get("extensionPack", [])),
        "Microsoft.VisualStudio.Code.ExtensionKind": "workspace",
        "Microsoft.VisualStudio.Code.LocalizedLanguages": "",
    }
    props = "\n".join(f"      <Property Id={quoteattr(k)} Value={quoteattr(v)} />" for k, v in properties.items())
    return f"""<?xml version="1.0" encoding="utf-8"?>
<PackageManifest Version="2.0.0" xmlns="http://schemas.microsoft.com/developer/vsx-schema/2011" xmlns:d="http://schemas.microsoft.com/developer/vsx-schema-design/2011">
  <Metadata>
    <Identity Language="en-US" Id={quoteattr(package["name"])} Version={quoteattr(package["version"])} Publisher={quoteattr(package["publisher"])} />
    <DisplayName>{escape(package.get("displayName", package["name"]))}</DisplayName>
    <Description xml:space="preserve">{escape(package.get("description", ""))}</Description>
    <Tags>{escape(tags)}</Tags>
    <Categories>{escape(categories)}</Categories>
    <GalleryFlags>Public</GalleryFlags>
    <Properties>
{props}
    </Properties>
  </Metadata>
  <Installation>
    <InstallationTarget Id="Microsoft.VisualStudio.Code" />
  </Installation>
  <Dependencies />
  <Assets>
    <Asset Type="Microsoft.VisualStudio.Code.Manifest" Path="extension/package.json" Addressable="true" />
  </Assets>
</PackageManifest>
"""


def content_types(names: list[str]) -> str:
    """``[Content_Types].xml`` covering the extension of every file in ``names``."""
    suffixes = sorted({PurePosixPath(n).suffix for n in names})
    unknown = [s for s in suffixes if s not in CONTENT_TYPES]
    if unknown:
        raise ValueError(f"no content type for {unknown}")
    defaults = "\n".join(f'  <Default Extension="{s}" ContentType="{CONTENT_TYPES[s]}" />' for s in suffixes)
    return (
        '<?xml version="1.0" encoding="utf-8"?>\n'
        '<Types xmlns="http://schemas.openxmlformats.org/package/2006/content-types">\n'
        f"{defaults}\n</Types>\n"
    )


def build(out_dir: Path, root: Path = EXTENSION) -> Path:
    """Writes ``out_dir/NAME-VERSION.vsix`` from the extension in ``root``; returns its path."""
    package = json.loads((root / "package.json").read_text())
    files = extension_files(package, root)
    entries: dict[str, bytes] = {"extension.vsixmanifest": manifest(package).encode()}
    for f in files:
        entries[f"extension/{f}"] = (root / f).read_bytes()
    entries = {"[Content_Types].xml": content_types(list(entries)).encode(), **entries}
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / f"{package['name']}-{package['version']}.vsix"
    partial = path.with_suffix(".vsix.partial")
    with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in entries.items():
            info = zipfile.ZipInfo(name, date_time=STAMP)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            z.writestr(info, data)
    partial.replace(path)
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--out", type=Path, default=Path("target/vscode"), help="the folder (default: %(default)s)")
    print(build(parser.parse_args().out))


if __name__ == "__main__":
    main()
