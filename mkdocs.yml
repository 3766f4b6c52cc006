site_name: telescale
site_description: A MuJoCo testbed for motion scaling in surgical teleoperation under delay
docs_dir: docs
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
nav:
  - Getting started: index.md
  - Trials: trials.md
  - Networks: networks.md
  - The study: study.md
  - The fit: fit.md
  - The operator: operator.md
  - The scene and scoring: scene.md
  - The environment: environment.md
  - Tuning: tuning.md
  - Live teleoperation: live.md
  - Extending: extending.md
  - API: api.md
  - Design: design.md
  - Speed: perf.md
  - History: history.md
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            heading_level: 3
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
