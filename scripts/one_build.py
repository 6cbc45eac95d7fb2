#!/usr/bin/env python3
"""Checks that `make test`'s three cargo builds share every dependency.

The CLI (`cargo build -p rewardc`), the Python extension (maturin's build of
`rewardc-py`) and the tests (`cargo test --workspace`) each resolve features
for their own set of packages. When a shared dependency ends up with other
features in one of them, cargo compiles it, and everything above it
(cranelift, serde, the workspace crates), once more. This script asks cargo
for each build's unit graph and fails on any shared unit whose features
differ, but for the `rewardc` facade, whose `cli` feature is the point.

Run by `make lint`; needs nothing beyond cargo (the unit graph is an unstable
flag, allowed here by RUSTC_BOOTSTRAP for this read-only query).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

BUILDS = {
    "cli": ["build", "--release", "-p", "rewardc"],
    "extension": ["build", "--release", "-p", "rewardc-py", "--lib", "--features", "bundle-cli"],
    "tests": ["test", "--release", "--workspace", "--no-run"],
}
# The facade is built with its command line for the CLI and the tests, without it for the extension.
ALLOWED = {"rewardc"}


def package_name(pkg_id: str) -> str:
    """`fnv@1.0.7` from `registry+...#fnv@1.0.7`, `rewardc` from `path+file:///.../rewardc#0.1.0`."""
    location, _, fragment = pkg_id.partition("#")
    if "@" in fragment:
        return fragment
    return location.rstrip("/").rsplit("/", 1)[-1] + "@" + fragment


def units(args: list[str]) -> dict[tuple[str, str], set[tuple[str, ...]]]:
    cargo = os.environ.get("CARGO", "cargo")
    env = dict(os.environ, RUSTC_BOOTSTRAP="1")
    out = subprocess.run(
        [cargo, *args, "-Z", "unstable-options", "--unit-graph"], env=env, check=True, capture_output=True, text=True
    ).stdout
    found: dict[tuple[str, str], set[tuple[str, ...]]] = {}
    for unit in json.loads(out)["units"]:
        if unit["mode"] != "build":
            continue
        found.setdefault((package_name(unit["pkg_id"]), unit["target"]["name"]), set()).add(
            tuple(sorted(unit["features"]))
        )
    return found


def main() -> int:
    graphs = {name: units(args) for name, args in BUILDS.items()}
    problems = []
    names = list(graphs)
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            for key in sorted(graphs[a].keys() & graphs[b].keys()):
                if key[0].split("@")[0] in ALLOWED or graphs[a][key] == graphs[b][key]:
                    continue
                problems.append(f"{key[0]} ({key[1]}): {a} {sorted(graphs[a][key])} vs {b} {sorted(graphs[b][key])}")
    if problems:
        print("dependencies built twice (different features in different builds):", file=sys.stderr)
        for p in problems:
            print("  " + p, file=sys.stderr)
        print(
            "ask for the same features in crates/rewardc/Cargo.toml's `cli` feature (see its comment)", file=sys.stderr
        )
        return 1
    shared = len(graphs["cli"].keys() & graphs["extension"].keys() & graphs["tests"].keys())
    print(f"one build: {shared} units shared by the CLI, the extension and the tests, with the same features")
    return 0


if __name__ == "__main__":
    sys.exit(main())
