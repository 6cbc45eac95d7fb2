# rewardc: `make demo` shows it working, `make test` runs every test.
# Both set up what they need on a fresh machine.

CARGO ?= cargo
REWARDC := target/release/rewardc
PAPER := rewards/paper/vanilla.reward rewards/paper/z_priority.reward \
         rewards/paper/axes_priority.reward rewards/paper/manhattan.reward

.PHONY: all build demo test test-rust fmt-check clean

all: build

build:
	$(CARGO) build --release -p rewardc

demo: build
	$(REWARDC) check $(PAPER)
	@for r in $(PAPER); do \
	  echo "== $$r on examples/paper_batch.json"; \
	  $(REWARDC) eval $$r --inputs examples/paper_batch.json || exit 1; \
	done

test-rust:
	$(CARGO) test --workspace

test: test-rust

fmt-check:
	$(CARGO) fmt --all -- --check

clean:
	$(CARGO) clean
	rm -rf .venv
