site_name: robotfb
site_description: Output-feedback task-space tracking of robot manipulators
repo_url: https://github.com/robotfb/robotfb
edit_uri: ""
docs_dir: docs
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight
hooks:
  - docs/hooks.py
exclude_docs: |
  hooks.py
  outputs/
  __pycache__/
validation:
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn
markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.details
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            members_order: source
            heading_level: 2
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - The paper's scenario: paper.md
  - Equations: EQUATIONS.md
  - Commands:
      - simulate: commands/simulate.md
      - config and plot: commands/config.md
      - compare: commands/compare.md
      - check-gains: check-gains.md
      - sweep: commands/sweep.md
      - tune: commands/tune.md
      - roa: commands/roa.md
      - robots, observers, trajectories: commands/list.md
  - Configuration: configuration.md
  - Scenarios: scenarios.md
  - Observers: observers.md
  - Controllers: controllers.md
  - URDF robots: urdf.md
  - Saved runs and data: data.md
  - Reports: report.md
  - Stability of the sampled loop: stability.md
  - Library: library.md
  - Plugin author's guide: plugins.md
  - Performance: performance.md
  - Errors and limits: errors.md
  - Development: development.md
  - API reference: api.md
  - Changelog: changelog.md
