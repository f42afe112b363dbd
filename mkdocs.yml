site_name: sim2real
site_description: Deep PILCO against Deep Q-Learning on the RoboMaster arena, in simulation and on a real robot
docs_dir: docs
site_dir: build/site
strict: true
# every page, link and anchor is checked: a broken one fails the (strict) build
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
not_in_nav: |
  figures/**
exclude_docs: |
  hooks.py
hooks:
  - docs/hooks.py

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

extra_css:
  - stylesheets/extra.css

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_submodules: true
            members_order: source
            filters: ["!^_"]
            heading_level: 2

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Guide:
      - Training: guide/training.md
      - Configuration: guide/configuration.md
      - Run format: guide/run-format.md
      - Sweeps and scaling out: guide/scaling.md
      - Deep PILCO: guide/pilco.md
      - Deep Q-Learning: guide/dqn.md
      - Other tasks: guide/tasks.md
      - The arena: guide/arena.md
      - Reality gap and transfer: guide/reality-gap.md
      - Real robot: guide/robot.md
      - Figures: guide/plots.md
  - Results:
      - results/index.md
      - Beside the paper: results/paper.md
      - Transfer study: results/transfer.md
      - Deep PILCO measured: results/pilco.md
      - Throughput: results/throughput.md
  - Reference:
      - reference/index.md
      - core: reference/core.md
      - world: reference/world.md
      - sensing: reference/sensing.md
      - robots: reference/robots.md
      - envs: reference/envs.md
      - agents: reference/agents.md
      - experiment: reference/experiment.md
      - analysis: reference/analysis.md
      - apps: reference/apps.md
