"""The hostile corpus (``tests/hostile/``) through ``rewardc.loads`` in a host process.

Each file, committed or generated from ``tests/hostile/cases.json``, is
loaded by a child Python process with its address space limited; the child
reports one line per file. A file must load (exit 0 in the manifest) or
raise :class:`rewardc.CompileError` (exit 1), within the kill guard, and the
child must not crash: a panic, stack overflow or abort kills it, and the
last reported case names the culprit.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[3]
HOSTILE = REPO / "tests" / "hostile"
# A kill guard, not a timing (the corpus costs about a minute of CPU, and a loaded machine may give
# it a tenth of a core).
GUARD_SECONDS = 1800
MEMORY_BYTES = 8 << 30

CHILD = r"""
import json, resource, sys
resource.setrlimit(resource.RLIMIT_AS, (MEMORY, MEMORY))
import rewardc

root = sys.argv[1]
for line in sys.stdin:
    case = json.loads(line)
    data = open(case["path"], "rb").read()
    arg = data.decode() if case["as_text"] else data
    try:
        reward = rewardc.loads(arg, name=case["name"])
        outcome = {"name": case["name"], "exit": 0, "terms": len(reward.term_names)}
    except rewardc.CompileError as e:
        outcome = {"name": case["name"], "exit": 1, "message": str(e)[:200]}
    print(json.dumps(outcome), flush=True)
"""


def expand(parts: list[list[object]]) -> bytes:
    """``parts`` concatenated, as ``crates/rewardc/tests/hostile.rs`` does."""
    out = []
    for text, count in parts:
        assert isinstance(text, str) and isinstance(count, int)
        if "{i}" in text:
            out.extend(text.replace("{i}", str(i)) for i in range(count))
        else:
            out.append(text * count)
    return "".join(out).encode()


def keyword_positions(template: str, keywords: list[str]) -> list[tuple[str, bytes]]:
    tokens = template.split(" ")
    out = []
    for k in keywords:
        for i in range(len(tokens) + 1):
            if i < len(tokens):
                out.append((f"keyword_{k}_at_{i}", " ".join([*tokens[:i], k, *tokens[i + 1 :]]).encode()))
            out.append((f"keyword_{k}_before_{i}", " ".join([*tokens[:i], k, *tokens[i:]]).encode()))
    return out


def corpus() -> list[tuple[str, bytes, int | None]]:
    cases: list[tuple[str, bytes, int | None]] = []
    for case in json.loads((HOSTILE / "cases.json").read_text()):
        if "template" in case:
            cases.extend((n, b, None) for n, b in keyword_positions(case["template"], case["keywords"]))
        elif "file" in case:
            cases.append((case["name"], (HOSTILE / case["file"]).read_bytes(), case["exit"]))
        else:
            cases.append((case["name"], expand(case["parts"]), case["exit"]))
    return cases


@pytest.mark.slow  # about 4 minutes on 2 shared cores (2,500 files, 10 MB ones among them)
def test_every_hostile_file_loads_or_raises_compile_error(tmp_path: Path) -> None:
    cases = corpus()
    assert len(cases) > 1000
    lines = []
    for name, data, _ in cases:
        path = tmp_path / f"{name}.reward"
        path.write_bytes(data)
        try:
            data.decode()
            as_text = True
        except UnicodeDecodeError:
            as_text = False
        lines.append(json.dumps({"name": name, "path": str(path), "as_text": as_text}))
        # Valid UTF-8 also goes in as bytes (the `compile_bytes` path).
        if as_text and len(data) < 1000:
            lines.append(json.dumps({"name": name + "#bytes", "path": str(path), "as_text": False}))
    child = subprocess.run(
        [sys.executable, "-c", CHILD.replace("MEMORY", str(MEMORY_BYTES)), str(tmp_path)],
        input="\n".join(lines) + "\n",
        capture_output=True,
        text=True,
        timeout=GUARD_SECONDS,
        check=False,
    )
    outcomes = [json.loads(line) for line in child.stdout.splitlines()]
    last = outcomes[-1]["name"] if outcomes else "(none)"
    assert child.returncode == 0, (
        f"the host process died (exit {child.returncode}) after {last}:\n{child.stderr[-2000:]}"
    )
    assert len(outcomes) == len(lines)
    expected = {name: exit for name, _, exit in cases}
    wrong = [o for o in outcomes if expected[o["name"].removesuffix("#bytes")] not in (None, o["exit"])]
    assert not wrong, wrong[:10]
    # Errors carry a diagnostic code.
    assert all("E0" in o["message"] for o in outcomes if o["exit"] == 1), [
        o for o in outcomes if o["exit"] == 1 and "E0" not in o["message"]
    ][:5]
