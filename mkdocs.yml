site_name: hfpc
site_description: Intelligent hybrid force/position control of a two-link arm, reproduced in MuJoCo with Pinocchio, logged to MCAP for Foxglove.
docs_dir: docs
site_dir: site
use_directory_urls: false  # site/index.html opens from disk, without a server
strict: true
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
  palette:
    scheme: default

hooks:
  - scripts/docs_hooks.py

markdown_extensions:
  - admonition
  - attr_list
  - toc:
      permalink: true
  - pymdownx.superfences

plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: null  # the docstrings are prose, not Google/NumPy sections
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            heading_level: 3
            members_order: source
            filters: ["!^_"]

nav:
  - Home: index.md
  - Tutorial: tutorial.md
  - Reproducing the paper: paper.md
  - The learning preset: learning.md
  - The redundant arm: redundant.md
  - The tracking verdict: verdict.md
  - Controllers: controllers.md
  - The model: model.md
  - The log and Foxglove: log.md
  - Sweeps: sweeps.md
  - Reliability: reliability.md
  - Performance: performance.md
  - Development: development.md
  - Scenario parameters: parameters.md
  - API reference: api.md
