site_name: tropism
site_description: Plant tropism as a growing Kirchhoff rod driven by auxin transport
repo_name: tropism
docs_dir: docs
exclude_docs: |
  hooks.py
hooks:
  - docs/hooks.py
theme:
  name: material
  features:
    - content.code.copy
    - navigation.sections
    - toc.follow
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Scenario files: scenarios.md
  - Command line: cli.md
  - Outputs: outputs.md
  - Python: python.md
  - Sweeps: sweeps.md
  - Fitting: fitting.md
  - FEM mode: fem.md
  - Validation: validation.md
  - Performance: performance.md
  - API reference:
      - tropism: api/tropism.md
      - coupling: api/coupling.md
      - rod: api/rod.md
      - tissue: api/tissue.md
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_toc_entry: false
            members_order: source
            show_signature_annotations: true
            separate_signature: true
            show_if_no_docstring: false
            filters: ["!^_"]
