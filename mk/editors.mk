# Editors: the tree-sitter grammar (editors/tree-sitter-reward) and Neovim
# as a real client of `rewardc lsp` (editors/nvim), both tested by
# `make test-editors`, which `make test` runs. Its setup is idempotent and
# installs, when missing: the tree-sitter CLI (crates.io) into .tools/,
# Debian's neovim (through setup-system), and python/requirements-editors.txt into the venv.

TOOLS := .tools
TREE_SITTER_CLI_VERSION := 0.27.1
TREE_SITTER := $(TOOLS)/bin/tree-sitter
TS_GRAMMAR := editors/tree-sitter-reward
TS_BUILD := target/tree-sitter
# The committed parser (ABI 15), for the Python tests.
TS_LIB := $(TS_BUILD)/reward.so
# The same grammar generated for ABI 14, which Debian's Neovim 0.7 (tree-sitter 0.20) loads.
NVIM_PARSER := $(TS_BUILD)/nvim/parser/reward.so
NVIM ?= nvim

.PHONY: editors-setup test-editors test-tree-sitter-corpus tree-sitter-generate nvim-parser

# Built unoptimized (--debug): 5.4 CPU-minutes instead of 12.6 for the release
# build, measured on this machine; generating this grammar takes 1.5 s instead of 0.8 s.
# Without the default `qjs-rt` feature (QuickJS compiled in to run grammar.js),
# `generate` runs grammar.js with Debian's node instead, and the parser it
# writes is the same file; the compile took 305 CPU s here (load 13) against
# 398 CPU s with the default features in the last fresh-clone run (load 9-11).
# Both in `make test`'s environment lane, which mostly waits on downloads:
# the CLI's compile there uses a core the Rust lane leaves free.
ENV_LANE += $(TREE_SITTER) $(VENV)/.editors-installed
$(TREE_SITTER):
	$(CARGO) install tree-sitter-cli --version $(TREE_SITTER_CLI_VERSION) --locked --debug --no-default-features --root $(TOOLS)

# Debian's neovim (0.7.2 on bookworm), and the node and gcc that generate and
# compile the parser, installed by `make setup-system` when missing.
APT_PACKAGES += neovim nodejs gcc

$(VENV)/.editors-installed: python/requirements-editors.txt $(VENV)/.installed
	$(PIP_INSTALL) -r python/requirements-editors.txt -c python/requirements.txt
	touch $@

editors-setup: $(TREE_SITTER) setup-system $(VENV)/.editors-installed

# Regenerate the committed parser after editing grammar.js (a test checks it is current).
tree-sitter-generate: $(TREE_SITTER)
	cd $(TS_GRAMMAR) && $(abspath $(TREE_SITTER)) generate

$(TS_LIB): $(TS_GRAMMAR)/src/parser.c $(TS_GRAMMAR)/src/tree_sitter/parser.h
	mkdir -p $(@D)
	gcc -shared -fPIC -O2 -I $(TS_GRAMMAR)/src $< -o $@

$(NVIM_PARSER): $(TS_GRAMMAR)/grammar.js $(TREE_SITTER)
	rm -rf $(TS_BUILD)/abi14 && mkdir -p $(@D)
	$(TREE_SITTER) generate --abi 14 -o $(TS_BUILD)/abi14 $(TS_GRAMMAR)/grammar.js
	gcc -shared -fPIC -O2 -I $(TS_BUILD)/abi14 $(TS_BUILD)/abi14/parser.c -o $@

nvim-parser: $(NVIM_PARSER)

test-tree-sitter-corpus: $(TREE_SITTER)
	cd $(TS_GRAMMAR) && $(abspath $(TREE_SITTER)) test

test-editors: build editors-setup test-tree-sitter-corpus $(TS_LIB) $(NVIM_PARSER)
	REWARDC=$(REWARDC) TREE_SITTER=$(TREE_SITTER) NVIM=$(NVIM) NVIM_PARSER=$(NVIM_PARSER) \
	  $(PY) -m pytest editors/tests -q

TEST_EXTRA += test-editors
