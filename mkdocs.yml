# The documentation site: the Markdown pages of docs/ built by MkDocs with the
# Material theme, and an API reference from the package's docstrings
# (mkdocstrings). Build: .venv/bin/pip install -c requirements.lock '.[docs]'
# && .venv/bin/mkdocs build --strict (a broken link or a page missing from
# the nav fails). Why MkDocs: docs/index.md.
site_name: grainlink
site_description: Discrete element simulation of cohesive granular media
# A placeholder: the project has no public home yet.
repo_url: https://github.com/grainlink/grainlink
repo_name: grainlink/grainlink
edit_uri: blob/main/docs/
docs_dir: docs
site_dir: site
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - search.suggest
    - search.highlight
    - content.code.copy
  palette:
    - scheme: default
      toggle: {icon: material/brightness-7, name: Dark mode}
    - scheme: slate
      toggle: {icon: material/brightness-4, name: Light mode}

# Every page must be in the nav, every link must point at a page or a file
# of docs/, every #anchor must exist: each of these fails the strict build.
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

nav:
  - Home: index.md
  - User guide: guide.md
  - Scenario files: scenario.md
  - Doublet laboratory: lab.md
  - Material laboratory: material-tests.md
  - Campaigns: campaigns.md
  - Calibration: calibration.md
  - Theory: theory.md
  - Validation:
      - Delenne et al. 2002: validation/delenne2002.md
  - Performance: performance.md
  - API reference: api.md

markdown_extensions:
  - tables
  - admonition
  - attr_list
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences

# The law classes of the API reference, made at import from the engine's schema.
hooks:
  - docs_hooks.py

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [python]
          options:
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            heading_level: 2
            docstring_style: sphinx
            filters: ["!^_"]
