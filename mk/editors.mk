# Editors: the tree-sitter grammar (editors/tree-sitter-reward) and Neovim
# as a real client of `rewardc lsp` (editors/nvim), both tested by
# `make test-editors`, which `make test` runs. Its setup is idempotent and
# installs, when missing: Debian's neovim and gcc (through setup-system), and
# python/requirements-editors.txt into the venv. It builds no tree-sitter CLI.
#
# The generated parsers are committed, both from grammar.js by the CLI of
# TREE_SITTER_CLI_VERSION: src/ (ABI 15: the Python tests, Neovim 0.11 and
# later, Helix, Zed) and abi14/parser.c (ABI 14, which Debian's Neovim 0.7,
# tree-sitter 0.20, loads; compiled against src/tree_sitter/parser.h), with
# generated.sha256, the sha256 of grammar.js and of each generated file.
# `make test-editors` compiles both with gcc, runs the corpus on both
# (editors/tests/tree_sitter_corpus.py reads it as `tree-sitter test` does)
# and checks the sums: a grammar.js edited without regenerating fails there.
# After editing grammar.js, one command regenerates both ABIs and the sums:
#
#   make tree-sitter-generate
#
# and `make check-grammar` regenerates both into target/ and compares them
# byte for byte with the committed files, then runs the CLI's own
# `tree-sitter test`. Both install the CLI into .tools/ and node (apt) first.

TOOLS := .tools
TREE_SITTER_CLI_VERSION := 0.27.1
TREE_SITTER := $(TOOLS)/bin/tree-sitter
TS_GRAMMAR := editors/tree-sitter-reward
TS_BUILD := target/tree-sitter
# What `generate` writes, relative to TS_GRAMMAR: ABI 15 into src/, and of ABI 14 the parser
# (its headers, grammar.json and node-types.json are src/'s, which check-grammar checks).
TS_GENERATED := src/parser.c src/grammar.json src/node-types.json \
                src/tree_sitter/alloc.h src/tree_sitter/array.h src/tree_sitter/parser.h abi14/parser.c
TS_SUMS := generated.sha256
# The committed parser (ABI 15), for the Python tests.
TS_LIB := $(TS_BUILD)/reward.so
# The committed ABI 14 parser, for Debian's Neovim 0.7.
NVIM_PARSER := $(TS_BUILD)/nvim/parser/reward.so
NVIM ?= nvim

.PHONY: editors-setup test-editors tree-sitter-generate check-grammar grammar-tools nvim-parser

# Built unoptimized (--debug): 5.4 CPU-minutes instead of 12.6 for the release
# build, measured on this machine; generating this grammar takes 1.5 s instead of 0.8 s.
# Without the default `qjs-rt` feature (QuickJS compiled in to run grammar.js),
# `generate` runs grammar.js with Debian's node instead, and the parser it
# writes is the same file; the compile took 305 CPU s here (load 13) against
# 398 CPU s with the default features in the last fresh-clone run (load 9-11).
$(TREE_SITTER):
	$(CARGO) install tree-sitter-cli --version $(TREE_SITTER_CLI_VERSION) --locked --debug --no-default-features --root $(TOOLS)

# What regenerating needs and `make test` does not: the CLI, and node to run grammar.js.
grammar-tools: $(TREE_SITTER)
	@$(MAKE) --no-print-directory setup-system APT_PACKAGES=nodejs

# Debian's neovim (0.7.2 on bookworm) and the gcc that compiles the parsers,
# installed by `make setup-system` when missing.
APT_PACKAGES += neovim gcc

ENV_LANE += $(VENV)/.editors-installed
$(VENV)/.editors-installed: python/requirements-editors.txt $(VENV)/.installed
	$(PIP_INSTALL) -r python/requirements-editors.txt -c python/requirements.txt
	touch $@

editors-setup: setup-system $(VENV)/.editors-installed

# Both ABIs into DIR/src and DIR/abi14, as the CLI writes them.
define ts_generate
	rm -rf $(1)/src $(1)/abi14
	$(abspath $(TREE_SITTER)) generate -o $(1)/src $(TS_GRAMMAR)/grammar.js
	$(abspath $(TREE_SITTER)) generate --abi 14 -o $(1)/abi14 $(TS_GRAMMAR)/grammar.js
endef

# Regenerate the committed parsers and their sums after editing grammar.js.
tree-sitter-generate: grammar-tools
	rm -rf $(TS_BUILD)/generate && mkdir -p $(TS_BUILD)/generate
	$(call ts_generate,$(TS_BUILD)/generate)
	cp -r $(TS_BUILD)/generate/src/. $(TS_GRAMMAR)/src/
	mkdir -p $(TS_GRAMMAR)/abi14 && cp $(TS_BUILD)/generate/abi14/parser.c $(TS_GRAMMAR)/abi14/
	cd $(TS_GRAMMAR) && { \
	  echo "# Written by \`make tree-sitter-generate\` (tree-sitter-cli $(TREE_SITTER_CLI_VERSION)): grammar.js and"; \
	  echo "# what the CLI generated from it. make test-editors checks it; so does \`sha256sum -c $(TS_SUMS)\`."; \
	  sha256sum grammar.js $(TS_GENERATED); } > $(TS_SUMS)

# Regenerate both ABIs into target/ and compare them byte for byte with the committed files
# (the ABI 14 headers and JSON files with src/'s), then run the corpus with the CLI itself. The
# CLI compiles the parser into TREE_SITTER_LIBDIR, by default ~/.cache/tree-sitter/lib/reward.so
# for every checkout, and reuses that file while it is newer than src/parser.c: another checkout's
# grammar would be tested. Here it goes to target/.
check-grammar: grammar-tools
	rm -rf $(TS_BUILD)/check && mkdir -p $(TS_BUILD)/check
	$(call ts_generate,$(TS_BUILD)/check)
	diff -r $(TS_BUILD)/check/src $(TS_GRAMMAR)/src
	diff -r -x parser.c $(TS_BUILD)/check/abi14 $(TS_GRAMMAR)/src
	cmp $(TS_BUILD)/check/abi14/parser.c $(TS_GRAMMAR)/abi14/parser.c
	cd $(TS_GRAMMAR) && sha256sum --check --strict --quiet $(TS_SUMS)
	cd $(TS_GRAMMAR) && TREE_SITTER_LIBDIR=$(abspath $(TS_BUILD)/check/lib) $(abspath $(TREE_SITTER)) test

$(TS_LIB): $(TS_GRAMMAR)/src/parser.c $(TS_GRAMMAR)/src/tree_sitter/parser.h
	mkdir -p $(@D)
	gcc -shared -fPIC -O2 -I $(TS_GRAMMAR)/src $< -o $@

$(NVIM_PARSER): $(TS_GRAMMAR)/abi14/parser.c $(TS_GRAMMAR)/src/tree_sitter/parser.h
	mkdir -p $(@D)
	gcc -shared -fPIC -O2 -I $(TS_GRAMMAR)/src $< -o $@

nvim-parser: $(NVIM_PARSER)

test-editors: build editors-setup $(TS_LIB) $(NVIM_PARSER)
	REWARDC=$(REWARDC) NVIM=$(NVIM) REWARD_TREE_SITTER_LIB=$(TS_LIB) NVIM_PARSER=$(NVIM_PARSER) \
	  $(PY) -m pytest editors/tests -q

TEST_EXTRA += test-editors
