# The backend differential test (python/tests/runtime/test_backends_generated.py)
# on freshly generated programs, for FUZZ_BACKENDS_SECONDS of wall time at
# nice 19; not part of `make test`, which runs the committed corpus
# (tests/backends/generated/). Failing chunks and summary.json go to
# runs/fuzz-backends/ (docs/reliability.md, "Emitted modules on generated
# programs").

FUZZ_BACKENDS_SECONDS ?= 1800

.PHONY: fuzz-backends

fuzz-backends: venv
	nice -n 19 $(PY) scripts/fuzz_backends.py --seconds $(FUZZ_BACKENDS_SECONDS) --out runs/fuzz-backends
