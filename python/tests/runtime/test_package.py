"""The package's rooms: what may import what, read from the source, and the typed top-level names.

`rewardc` is the runtime a training script imports, `rewardc.studies` the study tooling and
`rewardc.bench` the benchmark suite (see ARCHITECTURE.md). The runtime imports neither of the
others, the bench does not import the studies, and no module imports another module's private
names.
"""

from __future__ import annotations

import ast
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import REPO

PACKAGE = REPO / "python" / "rewardc"
MODULES = sorted(PACKAGE.rglob("*.py"))


def _name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _package(path: Path) -> str:
    name = _name(path)
    return name if path.name == "__init__.py" else name.rpartition(".")[0]


def _imports(path: Path) -> list[tuple[str, list[str], int]]:
    """Every import of `path`: the absolute module, the names imported from it, and the line."""
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found += [(alias.name, [], node.lineno) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            module = node.module or ""
            if node.level:
                base = _package(path).split(".")
                base = base[: len(base) - (node.level - 1)]
                module = ".".join([*base, module] if module else base)
            found.append((module, [alias.name for alias in node.names], node.lineno))
    return found


def _room(module: str) -> str:
    parts = module.split(".")
    if parts[0] != "rewardc":
        return "outside"
    return parts[1] if len(parts) > 1 and parts[1] in ("studies", "bench") else "runtime"


def test_the_runtime_imports_neither_the_studies_nor_the_bench_and_the_bench_not_the_studies() -> None:
    allowed = {"runtime": {"runtime"}, "bench": {"runtime", "bench"}, "studies": {"runtime", "studies"}}
    wrong = []
    for path in MODULES:
        room = _room(_name(path))
        for module, names, line in _imports(path):
            targets = [module] + [f"{module}.{n}" for n in names]
            rooms = {_room(t) for t in targets if _room(t) != "outside"}
            # `from rewardc import studies` names the studies room through the imported name.
            if rooms - allowed[room] and not (module == "rewardc" and all(_room(t) == "runtime" for t in targets[1:])):
                wrong.append(f"{path.relative_to(PACKAGE)}:{line} imports {module} {names}")
    assert not wrong, "\n".join(wrong)


def test_no_module_imports_another_modules_private_names() -> None:
    wrong = []
    for path in MODULES:
        package = _package(path)
        for module, names, line in _imports(path):
            if not module.startswith("rewardc"):
                continue
            # `from . import _x`: a private module of the importer's own package is its own.
            here = PACKAGE.parent / Path(*module.split("."))
            own = module == package and all(any(here.glob(f"{n}.py*")) or (here / n).is_dir() for n in names)
            private = [n for n in names if n.startswith("_") and not n.startswith("__") and not own]
            parts = module.split(".")
            # A private module may be imported by its own package (the bench's `_harness`, the runtime's
            # extension module `rewardc._native`), not from another room.
            for i, part in enumerate(parts):
                if part.startswith("_") and not part.startswith("__"):
                    owner = ".".join(parts[:i])
                    if not (package == owner or (package.startswith(owner + ".") and _room(package) == _room(owner))):
                        private.append(module)
            if private:
                wrong.append(f"{path.relative_to(PACKAGE)}:{line} imports {private} from {module}")
    assert not wrong, "\n".join(wrong)


def test_every_lazy_top_level_name_is_exported_and_typed() -> None:
    import rewardc

    tree = ast.parse((PACKAGE / "__init__.py").read_text())
    typed: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and isinstance(node.test, ast.Name) and node.test.id == "TYPE_CHECKING":
            typed |= {a.asname or a.name for n in node.body if isinstance(n, ast.ImportFrom) for a in n.names}
    lazy = set(rewardc._LAZY)
    assert lazy == typed, (lazy ^ typed, "each lazy name needs its TYPE_CHECKING import")
    assert lazy <= set(rewardc.__all__)
    for name in rewardc.__all__:
        assert getattr(rewardc, name) is not None, name
    # Each lazy name is the object its module defines.
    for name, module in rewardc._LAZY.items():
        assert getattr(rewardc, name) is getattr(__import__(module, fromlist=[name]), name), name


@pytest.mark.slow
def test_a_type_checker_sees_the_lazy_names_with_their_types(tmp_path: Path) -> None:
    script = tmp_path / "use.py"
    script.write_text(
        "import rewardc\nreveal_type(rewardc.wrap)\nreveal_type(rewardc.RewardHerReplayBuffer)\n"
        "reveal_type(rewardc.SourceError)\n"
    )
    # The script imports rewardc, and with it gymnasium, SB3 and torch: mypy's cache from `make lint-python`
    # (`mypy --strict python/rewardc`, the same configuration, the default cache dir) already holds them.
    # A copy, so this test never writes to it; without one (or a stale one), mypy checks them all again.
    cache = tmp_path / "cache"
    if (REPO / ".mypy_cache").is_dir():
        shutil.copytree(REPO / ".mypy_cache", cache)
    done = subprocess.run(
        [sys.executable, "-m", "mypy", "--no-error-summary", "--cache-dir", str(cache), str(script)],
        cwd=PACKAGE.parent.parent,
        capture_output=True,
        text=True,
        timeout=600,
    )
    revealed = [line for line in done.stdout.splitlines() if "Revealed type" in line]
    assert len(revealed) == 3, done.stdout + done.stderr
    assert "Overload(def (env: gymnasium.vector" in revealed[0], revealed[0]
    assert "rewardc.her.RewardHerReplayBuffer" in revealed[1], revealed[1]
    assert "rewardc.binding.SourceError" in revealed[2], revealed[2]
    # Not `Any` (what an untyped lazy attribute is); gymnasium's own `Space[Any]` may appear inside.
    assert not [line for line in revealed if line.endswith('Revealed type is "Any"')], revealed
