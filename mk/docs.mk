# The documentation site, its checks, and the VS Code package.
#
#   make docs       the static site from docs/ into site/ (MkDocs Material,
#                   mkdocs.yml; `mkdocs build --strict`: a broken link fails);
#                   serve it with `python3 -m http.server -d site`
#   make vsix       target/vscode/rewardc-VERSION.vsix from editors/vscode/ (no npm)
#   make test-docs  the site built strictly, three pages checked in headless
#                   Chromium, every command of docs/tutorial.md run, the .vsix built
#
# Setup on a fresh machine, idempotent and fast when done: the docs pins
# into .venv (python/requirements-docs.txt on top of requirements.txt), and
# Debian's chromium (APT_PACKAGES, installed by setup-system when missing).

DOCS_STAMP := $(VENV)/.docs-installed
# Installed in `make test`'s environment lane, beside the main pins.
ENV_LANE += $(DOCS_STAMP)

.PHONY: docs vsix test-docs test-docs-site test-docs-tutorial

APT_PACKAGES += chromium

$(DOCS_STAMP): python/requirements-docs.txt python/requirements.txt $(VENV)/.installed
	$(PIP_INSTALL) -r python/requirements-docs.txt -c python/requirements.txt
	touch $@

# Built every time (about 10 s): a strict build that failed must not leave
# a site that looks up to date. The lexer that highlights ```reward blocks is
# the installed package's (venv).
docs: $(DOCS_STAMP) $(VENV)/.built
	NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs build --strict --quiet

vsix: $(VENV)/.installed
	$(PY) editors/vsix.py --out target/vscode

test-docs-site: docs setup-system
	$(PY) -m pytest python/docs_tests/test_site_browser.py -q

# Every command of docs/tutorial.md, with a short training budget.
test-docs-tutorial: build venv
	$(PY) -m pytest python/docs_tests/test_tutorial.py -q

test-docs: test-docs-site test-docs-tutorial vsix

TEST_EXTRA += test-docs
