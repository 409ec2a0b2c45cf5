# The documentation site: `pip install -e '.[docs]'`, then `mkdocs serve` (live) or
# `mkdocs build --strict --site-dir /tmp/site` (what .ci/run does: a broken link or reference fails).
site_name: massgame
site_description: >-
  A browser-based choreography designer for robot mass games: swarms that keep their formations while
  they cross (Kobayashi, Endo and Matsuno 2018).
docs_dir: docs
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - navigation.indexes
    - content.code.copy
    - search.suggest
  palette:
    primary: indigo

extra_css:
  - stylesheets/extra.css

markdown_extensions:
  - admonition
  - attr_list
  - def_list
  - footnotes
  - tables
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.highlight
  - pymdownx.inlinehilite
  - pymdownx.superfences:
      custom_fences:
        - name: mermaid
          class: mermaid
          format: !!python/name:pymdownx.superfences.fence_code_format

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: ["."]
          options:
            docstring_style: google
            docstring_options:
              # The house writes "z, v: (N, 2) ..." for parameters that share a description, and
              # leaves types to the annotations: neither is an error here.
              warn_unknown_params: false
              warn_missing_types: false
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            filters: ["!^_"]
            heading_level: 2
            show_if_no_docstring: false
            merge_init_into_class: true

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

nav:
  - Home: index.md
  - Users:
      - Getting started: getting-started.md
      - The presets: presets.md
      - The designer: designer.md
      - The storyboard: storyboard.md
      - Commands: commands.md
      - The scenario file: scenario-file.md
      - Runs and checks: checks.md
      - Run folders and exports: exports.md
      - Tuning sweeps: sweeps.md
      - Repair: repair.md
      - Robustness: robustness.md
      - The ORCA baseline: orca.md
      - REST API: rest-api.md
      - Python API: python-api.md
      - Security: security.md
      - Performance: performance.md
  - Maintainers:
      - Architecture: architecture.md
      - Theory: theory.md
      - The designer's state model: state-model.md
      - Testing: testing.md
      - API reference:
          - api/index.md
          - Control terms: api/terms.md
          - Controller: api/controller.md
          - Storyboard and desired trajectory: api/geometry.md
          - Checks: api/checks.md
          - Runs and records: api/results.md
          - Studies: api/studies.md
