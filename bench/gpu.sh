#!/usr/bin/env bash
# The backends table of docs/performance.md on a CUDA device, in one command:
#
#     bench/gpu.sh                 # from anywhere in the repository; about 2-5 minutes
#
# It runs `python -m rewardc.bench --sections backends --device cuda --dtype float32` (float32 is
# what GPU simulators use) and prints the section it writes: rewardc-JAX against hand-written jnp
# on JAX's first GPU, rewardc-torch against hand-written torch (eager and torch.compile) on
# torch's first CUDA device, and the CPU JIT on the host. A framework without a CUDA device is
# skipped, and the table says why; so is one that is not installed. The section goes to a
# temporary file (or GPU_BENCH_OUT), never into docs/, until someone copies it there.
#
# Environment: PYTHON (default: the repository's .venv/bin/python, else python3), GPU_BENCH_OUT
# (the Markdown file to write), GPU_BENCH_ARGS (more arguments for the suite, e.g. `--quick`),
# GPU_BENCH_TIMEOUT (seconds, default 300).
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
python="${PYTHON:-}"
if [ -z "$python" ]; then
    if [ -x .venv/bin/python ]; then python=.venv/bin/python; else python=python3; fi
fi
out="${GPU_BENCH_OUT:-$(mktemp -d)/performance-gpu.md}"
plot="${out%.md}.png"

echo "== devices"
if command -v nvidia-smi >/dev/null 2>&1; then
    nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader || echo "nvidia-smi failed"
else
    echo "no nvidia-smi on PATH: no NVIDIA driver here, so the CUDA rows will be skipped"
fi
"$python" - <<'EOF' || true
try:
    import torch
    print("torch", torch.__version__, "CUDA available:", torch.cuda.is_available(),
          *(f"({torch.cuda.get_device_name(0)})",) if torch.cuda.is_available() else ())
except Exception as e:  # reported, not fatal: the suite skips torch then
    print("torch does not import:", e)
try:
    import jax
    print("jax", jax.__version__, "devices:", jax.devices())
except Exception as e:
    print("jax does not import:", e)
EOF

echo "== python -m rewardc.bench --sections backends --device cuda --dtype float32 ${GPU_BENCH_ARGS:-}"
# shellcheck disable=SC2086  # GPU_BENCH_ARGS is a list of arguments
timeout "${GPU_BENCH_TIMEOUT:-300}" "$python" -m rewardc.bench --sections backends \
    --device cuda --dtype float32 --out "$out" --backends-plot "$plot" ${GPU_BENCH_ARGS:-}

echo "== the section ($out, plot $plot)"
cat "$out"
