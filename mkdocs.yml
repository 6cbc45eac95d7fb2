# The documentation site: `make docs` builds it from docs/ into site/
# (mk/docs.mk). The pages of the diagnostic codes, the home page (README.md)
# and the copies of the repository files the pages link are added at build
# time by mk/docs_hooks.py, which also sets site_url from the one constant
# the binary links (rewardc_diagnostics::DOCS_URL).
site_name: rewardc
site_description: A reward-specification language and compiler for reinforcement learning
docs_dir: docs
site_dir: site
# Pages are NAME.html, so the site also works opened from disk, and a code's
# page has one address (DOCS_URL + codes/CODE.html).
use_directory_urls: false
strict: true

theme:
  name: material
  # Offline: the system's fonts, nothing from a font service.
  font: false
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

nav:
  - Home: index.md
  - Tutorial: tutorial.md
  - Language reference: language.md
  - Gymnasium guide: gymnasium.md
  - Python guide: python.md
  - Python API: api.md
  - MuJoCo Playground: playground.md
  - robosuite: robosuite.md
  - Editors: editors.md
  - Diagnostics:
      - codes/index.md
      - Lints: lints.md
  - Performance: performance.md
  - Reproduction: reproduction.md
  - Reliability: reliability.md

# The code pages are reached from codes/index.md, not the sidebar.
not_in_nav: |
  /codes/E*.md
  /codes/W*.md

validation:
  nav:
    omitted_files: info
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn

hooks:
  - mk/docs_hooks.py

plugins:
  # Not Material's `offline` plugin: it loads a script from the web for
  # pages opened from disk. Search needs the site served (python -m http.server -d site).
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [python]
          options:
            docstring_style: sphinx
            show_source: false
            show_root_heading: true
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            filters: ["!^_"]

markdown_extensions:
  - toc:
      permalink: true
  - tables
  - admonition
  - attr_list
  - md_in_html
  # ```reward blocks are highlighted by rewardc's Pygments lexer (the
  # `pygments.lexers` entry point of the installed package).
  - pymdownx.highlight:
      use_pygments: true
      # `language-reward` on each block's div (the browser check finds them by it).
      pygments_lang_class: true
  - pymdownx.superfences
  - pymdownx.inlinehilite
