# The documentation site: `make docs` (mkdocs build --strict, into site/), part of `make test`;
# tests/docs/test_docs_site.py opens the built pages in headless Chromium.
site_name: pdo-fmu
site_description: A MEMS cantilever in a Pulsed Digital Oscillator as a physics core, the closed-form map and FMI co-simulation FMUs
docs_dir: docs
site_dir: site
# plain files: the site also works opened from disk (site/index.html)
use_directory_urls: false
strict: true

exclude_docs: |
  gallery/make_gallery.py
  hooks.py

# the docstrings' Sphinx roles (:func:`x`) as plain code on the API page
hooks:
  - docs/hooks.py

theme:
  name: material
  # nothing from outside: the system's fonts, no web-font request
  font: false
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
  palette:
    scheme: default
    primary: indigo

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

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
            show_root_full_path: true
            heading_level: 2
            members_order: source
            show_signature_annotations: true
            separate_signature: true
            filters: ["!^_"]
            merge_init_into_class: true

markdown_extensions:
  - tables
  - admonition
  - attr_list
  - md_in_html
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.details
  - pymdownx.snippets:
      # bench/results.md is included on the performance page, never copied
      base_path: [.]
      check_paths: true

nav:
  - Home: index.md
  - Getting started: tour.md
  - Command line: commands.md
  - Design: design.md
  - Model: model.md
  - FMUs and importers: fmus.md
  - FMI 3.0: fmi3.md
  - Platforms: platforms.md
  - Robustness: robustness.md
  - Verification: verification.md
  - The PDO as a sensor: sensor.md
  - Findings:
      - Loop sign: findings/loop-sign.md
      - How many modes: findings/fidelity.md
      - Comparator offset: findings/offset.md
      - Design studies: findings/studies.md
  - Performance: performance.md
  - API reference: api.md
