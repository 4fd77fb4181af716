# The documentation site: the user guide in docs/ and an API reference built from the
# docstrings. `make docs` builds it in strict mode, offline (no CDN fonts, no plugin that
# fetches); CI runs it after the tests.
site_name: robomodel
site_description: >-
  Learn a robot's forward and inverse dynamics and kinematics from its own data, compare
  learners on fair protocols, and control with what was learned.
docs_dir: docs
site_dir: site
strict: true
# Python files under docs/ are build helpers, not pages.
exclude_docs: |
  *.py

theme:
  name: material
  font: false
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.superfences
  - pymdownx.highlight:
      use_pygments: true

# Every relative link and anchor must resolve. The studies' result pages (results.md in
# docs/<study>/...) are reached from the guide pages, not from the nav.
validation:
  omitted_files: info
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

# Links from a guide page to a repository file outside docs/ (they work on GitHub).
hooks:
  - docs/api/hooks.py

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            docstring_section_style: table
            # Sphinx roles as links, lazy exports, re-exports shown once (see the file).
            extensions:
              - docs/api/numpydoc.py:Numpydoc
            filters: ["!^_"]
            heading_level: 2
            members_order: source
            merge_init_into_class: true
            separate_signature: true
            show_root_heading: true
            show_root_full_path: true
            show_signature_annotations: true
            signature_crossrefs: true
            # Module constants (KINDS, MAX_HEADER_BYTES ...) are API, and docstrings link to them.
            show_if_no_docstring: true
            show_source: false
            show_symbol_type_heading: true
            show_symbol_type_toc: true
            summary: true

nav:
  - Home: index.md
  - Guide:
      - Your robot, your data: your-robot.md
      - Robots, plants and data: robots.md
      - Learners: learners.md
      - Prediction latency: latency.md
      - Controllers: controllers.md
      - Studies: studies.md
      - Forward dynamics: forward-dynamics.md
      - The regression family: regression.md
      - Inverse kinematics: ik.md
      - Trajectory tracking: control-tracking.md
      - Resolved-motion-rate control: control-rmrc.md
      - Cutting: cutting.md
      - DeepMPC: deepmpc.md
      - Running benchmarks: engine.md
      - Reliability: reliability.md
  - Architecture: architecture.md
  - API reference:
      - Overview: api/index.md
      - Errors: api/errors.md
      - Shared types: api/types.md
      - Saving and files: api/saving.md
      - Checked arrays and threads: api/utilities.md
      - Data: api/data.md
      - Datasets: api/datasets.md
      - Robots: api/robots.md
      - Learners: api/learners.md
      - Models: api/models.md
      - Inverse kinematics: api/ik.md
      - Control: api/control.md
      - Environments: api/envs.md
      - Evaluation: api/eval.md
      - Collection: api/collect.md
      - Benchmarks: api/bench.md
