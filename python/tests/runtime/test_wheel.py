"""The wheel a user installs: built by ``maturin build --release``, installed
with pip into a throwaway venv that holds nothing else but numpy, and used
there through ``import rewardc`` and the ``rewardc`` command (the Rust
binary the wheel carries in ``rewardc/bin/``, which the console script runs).

Everything is installed offline (``--no-index``) from a directory holding the
wheel and a numpy wheel downloaded beforehand, so the venv cannot pick up
anything from the development environment.
"""

from __future__ import annotations

import json
import shutil
import struct
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[3]
MAX_EXTENSION_BYTES = MAX_BINARY_BYTES = MAX_WHEEL_BYTES = 10 * 1024 * 1024

pytestmark = pytest.mark.slow


def elf_sections(data: bytes) -> set[str]:
    """The section names of a 64-bit little-endian ELF file."""
    assert data[:4] == b"\x7fELF" and data[4] == 2 and data[5] == 1, "not a 64-bit little-endian ELF file"
    shoff = struct.unpack_from("<Q", data, 0x28)[0]
    shentsize, shnum, shstrndx = struct.unpack_from("<HHH", data, 0x3A)
    names_offset = struct.unpack_from("<Q", data, shoff + shstrndx * shentsize + 0x18)[0]
    sections = set()
    for i in range(shnum):
        name = struct.unpack_from("<I", data, shoff + i * shentsize)[0]
        end = data.index(b"\0", names_offset + name)
        sections.add(data[names_offset + name : end].decode())
    return sections


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("wheels")
    maturin = shutil.which("maturin", path=str(Path(sys.executable).parent))
    assert maturin is not None, "maturin is not installed in the test environment"
    subprocess.run([maturin, "build", "--release", "--quiet", "-o", str(out)], cwd=ROOT, check=True)
    wheels = list(out.glob("rewardc-*.whl"))
    assert len(wheels) == 1, wheels
    return wheels[0]


def test_the_wheel_is_abi3_and_stripped(wheel: Path) -> None:
    assert "-cp311-abi3-" in wheel.name, wheel.name
    assert wheel.stat().st_size <= MAX_WHEEL_BYTES, f"{wheel.name} is {wheel.stat().st_size} bytes"
    with zipfile.ZipFile(wheel) as z:
        [extension] = [n for n in z.namelist() if n.startswith("rewardc/_native") and n.endswith(".so")]
        info = z.getinfo(extension)
        assert info.file_size <= MAX_EXTENSION_BYTES, f"{extension} is {info.file_size} bytes"
        native = z.read(extension)
        binary = z.getinfo("rewardc/bin/rewardc")
        assert binary.file_size <= MAX_BINARY_BYTES, f"the rewardc binary is {binary.file_size} bytes"
        assert (binary.external_attr >> 16) & 0o111, "the rewardc binary is not executable"
        command_line = z.read(binary)
        metadata = next(n for n in z.namelist() if n.endswith(".dist-info/METADATA"))
        meta = z.read(metadata).decode()
    for name, data in (("extension", native), ("binary", command_line)):
        sections = elf_sections(data)
        assert not {s for s in sections if s.startswith(".debug")}, (name, sorted(sections))
        assert ".symtab" not in sections, name
    # One command line, the binary's: clap (named in its panic locations) is linked there only.
    assert b"clap_builder" in command_line and b"clap_builder" not in native
    # The training stack is an extra; the base install needs numpy only.
    assert "Provides-Extra: train" in meta
    requires = [line for line in meta.splitlines() if line.startswith("Requires-Dist:")]
    base = [r for r in requires if "extra ==" not in r]
    assert base and all(r.startswith("Requires-Dist: numpy") for r in base), requires
    train = " ".join(r for r in requires if "extra == 'train'" in r or 'extra == "train"' in r)
    for package in ("stable-baselines3", "torch"):
        assert package in train, requires


def test_a_fresh_venv_with_numpy_and_the_wheel(wheel: Path, tmp_path: Path) -> None:
    links = tmp_path / "links"
    links.mkdir()
    shutil.copy(wheel, links)
    pip = [sys.executable, "-m", "pip", "--disable-pip-version-check", "-q"]
    subprocess.run([*pip, "download", "--no-deps", "-d", str(links), f"numpy=={np.__version__}"], check=True)
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    python, rewardc = venv / "bin" / "python", venv / "bin" / "rewardc"
    offline = ["install", "--no-index", "--find-links", str(links)]
    subprocess.run(
        [str(python), "-m", "pip", "--disable-pip-version-check", "-q", *offline, str(links / wheel.name)], check=True
    )
    installed = subprocess.run([str(python), "-m", "pip", "list", "--format", "json"], capture_output=True, check=True)
    names = {p["name"].lower() for p in json.loads(installed.stdout)}
    assert names - {"pip", "setuptools", "wheel"} == {"rewardc", "numpy"}, names

    # The library, away from the repository (so the source tree cannot be imported).
    script = (
        "import rewardc, numpy as np\n"
        "r = rewardc.loads('reward r\\ninput x: scalar\\nterm t = 2 * x\\n')\n"
        "out = r.evaluate(x=np.array([1.0, 2.5]))\n"
        "print(rewardc.__file__, out.total.tolist())\n"
    )
    run = subprocess.run([str(python), "-c", script], cwd=tmp_path, capture_output=True, text=True, check=True)
    assert str(venv) in run.stdout and "[2.0, 5.0]" in run.stdout, run.stdout

    # The command line.
    check = subprocess.run(
        [str(rewardc), "check", str(ROOT / "rewards/paper/vanilla.reward")], capture_output=True, text=True
    )
    assert check.returncode == 0 and check.stdout.startswith("ok"), check.stdout + check.stderr
    bad = tmp_path / "bad.reward"
    bad.write_text("reward r\ninput x: scalar\nterm t = y\n")
    check = subprocess.run([str(rewardc), "check", str(bad)], capture_output=True, text=True)
    assert check.returncode == 1 and "E0003" in check.stdout, check.stdout + check.stderr
    batch = ["--inputs", str(ROOT / "examples/goal_batch.json")]
    evaluated = subprocess.run(
        [str(rewardc), "eval", str(ROOT / "rewards/paper/vanilla.reward"), *batch],
        capture_output=True,
        text=True,
        check=True,
    )
    result = json.loads(evaluated.stdout)
    assert "total" in result and len(result["total"]) > 0, result
    formatted = subprocess.run(
        [str(rewardc), "fmt", "--check", str(ROOT / "rewards/paper/vanilla.reward")], capture_output=True, text=True
    )
    assert formatted.returncode == 0, formatted.stdout + formatted.stderr


def _closure(requirements: list[str], extras: set[str]) -> set[str]:
    """The distributions installed here that `requirements` (for `extras`) need, transitively.

    A requirement on the wheel's own package (`rewardc[gym]`) adds that extra's requirements.
    """
    from importlib import metadata

    from packaging.requirements import Requirement
    from packaging.utils import canonicalize_name

    needed: set[str] = set()
    todo = [(r, extra) for r in requirements for extra in extras | {""}]
    while todo:
        text, extra = todo.pop()
        req = Requirement(text)
        if req.marker is not None and not req.marker.evaluate({"extra": extra}):
            continue
        name = canonicalize_name(req.name)
        if name == "rewardc":
            todo += [(r, e) for r in requirements for e in req.extras]
            continue
        if name in needed:
            continue
        needed.add(name)
        todo += [(r, e) for r in metadata.requires(name) or [] for e in req.extras | {""}]
    return needed


def _venv_with(tmp_path: Path, wheel: Path, extra: str) -> Path:
    """A fresh venv into which pip installs `rewardc[extra]` from the wheel, offline.

    pip finds nothing but the wheel; the extra's dependencies are the ones installed here, linked
    into the venv (the same files, at no cost in time or space), and only those the wheel's metadata
    declares for the extra, transitively. So the install succeeds only if every declared dependency
    resolves, and the entry points run only if the extra declares everything they import.
    """
    from importlib import metadata

    with zipfile.ZipFile(wheel) as z:
        meta = z.read(next(n for n in z.namelist() if n.endswith(".dist-info/METADATA"))).decode()
    requires = [line.split(":", 1)[1].strip() for line in meta.splitlines() if line.startswith("Requires-Dist:")]
    venv = tmp_path / f"venv-{extra}"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    [site] = (venv / "lib").glob("python3*/site-packages")
    for name in sorted(_closure(requires, {extra})):
        dist = metadata.distribution(name)
        assert dist.files is not None, f"{name} has no RECORD: cannot link it"
        root = Path(str(dist.locate_file("")))
        for top in {f.parts[0] for f in dist.files if f.parts[0] != ".."}:
            if not (site / top).exists():
                (site / top).symlink_to(root / top)
    links = tmp_path / f"links-{extra}"
    links.mkdir()
    shutil.copy(wheel, links)
    install = [str(venv / "bin" / "python"), "-m", "pip", "--disable-pip-version-check", "-q", "install"]
    subprocess.run([*install, "--no-index", "--find-links", str(links), f"rewardc[{extra}]"], check=True, timeout=300)
    return venv


def test_the_train_extra_runs_rewardc_train(wheel: Path, tmp_path: Path) -> None:
    venv = _venv_with(tmp_path, wheel, "train")
    out = tmp_path / "run"
    cmd = [str(venv / "bin" / "rewardc"), "train", str(ROOT / "rewards/paper/vanilla.reward"), "--timesteps", "100"]
    cmd += ["--eval-freq", "100", "--eval-episodes", "1", "--checkpoint-freq", "100", "--out", str(out)]
    done = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout + done.stderr
    record = json.loads((out / "run.json").read_text())
    assert record["status"] == "finished" and record["timesteps_done"] == 100, record
    # The run was made by the venv's interpreter (not this one), so with the wheel's package.
    assert record["provenance"]["command"][0].startswith(str(venv)), record["provenance"]


def test_the_studies_extra_runs_rewardc_report(wheel: Path, tmp_path: Path) -> None:
    venv = _venv_with(tmp_path, wheel, "studies")
    study = tmp_path / "study"
    shutil.copytree(ROOT / "studies" / "fetchreach-v4-ddpg", study, ignore=shutil.ignore_patterns("report"))
    # Two rewards of two seeds each are a study to the report as 5 x 5 are (every table, test and figure,
    # so every import), at half the CPU (13 s instead of 23 s measured here).
    for reward in sorted((study / "runs").iterdir()):
        for run in sorted(reward.glob("seed_*")):
            if reward.name not in ("vanilla", "axes_priority") or run.name not in ("seed_0", "seed_1"):
                shutil.rmtree(run)
        if not any(reward.iterdir()):
            reward.rmdir()
    cmd = [str(venv / "bin" / "rewardc"), "report", str(study), "--no-trajectories", "--resamples", "200"]
    done = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout + done.stderr
    assert (study / "report" / "report.md").exists() and (study / "report" / "learning_curves.png").exists()
    where = subprocess.run(
        [str(venv / "bin" / "python"), "-c", "import rewardc.studies.sweep as s; print(s.__file__)"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        check=True,
    )
    assert where.stdout.startswith(str(venv)), where.stdout
