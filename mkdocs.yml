# limbsim's documentation: `make docs` builds it into site/ with warnings as errors.
# The CLI and scenario references, the JSON Schema and the tutorials' outputs are generated at
# build time by docs/_hooks/generate.py from the code itself (nothing generated is committed).
site_name: limbsim
site_description: Subject-specific human limb dynamics
repo_url: ""
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  _hooks/
hooks:
  - docs/_hooks/generate.py
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.arithmatex:
      generic: true
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            members_order: source
            show_signature_annotations: true
            separate_signature: true
nav:
  - Getting started: index.md
  - Tutorials:
      - The knee extension (FES): tutorials/knee-extension.md
      - The pendulum test: tutorials/pendulum-test.md
  - Physics: physics.md
  - Reference:
      - Scenario files: reference/scenario.md
      - Command line: reference/cli.md
      - Python API: reference/api.md
  - Validation: validation.md
