site_name: jaxpursuit
site_description: >-
  A JAX float64 bifurcation, continuation and sweep engine for pursuit-evasion dynamics:
  Shekhawat & Sinha's circular pursuit reproduced, and the reachable engagement set.
docs_dir: docs
site_dir: site
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

# docs/README.md describes the folder for readers of the repository (index.md is the
# site's front page); docs/paper/table2.md is a part of the reproduce run's output
exclude_docs: |
  /README.md
  /_ext/
not_in_nav: |
  paper/table2.md

nav:
  - Home: index.md
  - Using it:
      - Models: models.md
      - Continuation: continuation.md
      - Periodic orbits: cycles.md
      - Sweeps and the reachable set: sweeps.md
      - Two-parameter curves: curves.md
      - Simulation and ensembles: simulation.md
      - Checkpoints: checkpoints.md
      - Distributed runs: distributed.md
      - The real aircraft: aircraft.md
      - Command line: cli.md
  - The paper, reproduced: paper/report.md
  - Inside:
      - Architecture: architecture.md
      - Performance: performance.md
      - Reference values: reference-values.md
  - API reference: api.md

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.inlinehilite
  - pymdownx.details
  - pymdownx.superfences:
      custom_fences:
        - name: mermaid
          class: mermaid
          format: !!python/name:pymdownx.superfences.fence_code_format

plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            extensions:
              - docs/_ext/rst_roles.py:RstRoles
            docstring_style: google
            docstring_options:
              returns_multiple_items: false
              warn_missing_types: false
              warn_unknown_params: false
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            filters: ["!^_"]
            heading_level: 3
            merge_init_into_class: true
            show_signature_annotations: false
            separate_signature: true

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
