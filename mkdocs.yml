# The docs site: `make docs` (or `mkdocs build --strict`) writes it to site/.
# Built offline: no plugin fetches anything, the Python API is read from the sources by griffe
# (static analysis, no import of torch or of the compiled extension, whose stub _core.pyi is read).
site_name: pcdp
site_description: Planner-conditioned diffusion for coordinated multi-agent exploration
docs_dir: docs
# docs/_ext holds the build's own griffe extension, not pages.
exclude_docs: |
  /_ext/
site_dir: site
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.suggest

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.inlinehilite
  # The tutorial shows example files as they are (one source): --8<-- "examples/...".
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [python]
          options:
            extensions:
              - docs/_ext/griffe_doctests.py:FenceDoctests
            docstring_style: sphinx
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            filters: ["!^_"]
            show_if_no_docstring: false
            heading_level: 2

validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn

nav:
  - Home: index.md
  - Tutorial: tutorial.md
  - Guides:
      - Run an episode: guides/run-an-episode.md
      - Evaluate methods: guides/evaluate.md
      - Make demonstrations: guides/demonstrations.md
      - Train a model: guides/train.md
      - PettingZoo and Gymnasium: guides/environments.md
      - Robots under physics: guides/physics.md
      - Foxglove logs: guides/foxglove.md
      - Scaling out with Ray: guides/ray.md
      - ONNX export and engines: guides/onnx.md
  - Reference: reference.md
  - Results: results.md
  - Experiments: experiments.md
  - Shipped models: models.md
  - Design: design.md
  - API:
      - Python API: api/index.md
      - pcdp._core (simulator): api/core.md
      - Policy and models: api/policy.md
      - Environments: api/env.md
      - Methods and evaluation: api/methods.md
      - Training: api/training.md
      - Demonstrations, DAgger and Ray: api/data.md
      - Console scripts: api/cli.md
      - Rust API (cargo doc): api/rust.md
