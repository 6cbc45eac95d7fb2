"""Times `rewardc check` on a hostile case of `cases.json` at a quarter and at full size.

    python3 tests/hostile/scale.py target/debug/rewardc many_params many_unknown_names

Each case's repeated parts are scaled to 25% and 100% of their count; the
best of two runs is printed with the exit code. The figures are quoted in
docs/reliability.md; they are timings, so they live here, not in a test.
"""

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def expand(parts: list[list], scale: float) -> str:
    out = []
    for text, count in parts:
        if count > 1:
            count = int(count * scale)
        if "{i}" in text:
            out.extend(text.replace("{i}", str(i)) for i in range(count))
        else:
            out.append(text * count)
    return "".join(out)


def main() -> None:
    binary, names = sys.argv[1], sys.argv[2:]
    cases = {c["name"]: c for c in json.loads((Path(__file__).parent / "cases.json").read_text())}
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "case.reward"
        for name in names:
            row = [name]
            for scale in (0.25, 1.0):
                path.write_text(expand(cases[name]["parts"], scale))
                best, code = float("inf"), None
                for _ in range(2):
                    start = time.perf_counter()
                    code = subprocess.run([binary, "check", str(path)], capture_output=True).returncode
                    best = min(best, time.perf_counter() - start)
                row.append(f"{scale:.0%}: {best:.2f} s (exit {code})")
            print(*row, sep="  ")


if __name__ == "__main__":
    main()
