site_name: trackopt
site_description: Force models and optimal control for tracked (skid-steered) vehicles on slopes and soft soil
docs_dir: docs
site_dir: site
strict: true
theme:
  name: readthedocs
markdown_extensions:
  - toc:
      permalink: true
  - tables
  - admonition
  - fenced_code
plugins:
  - search
  - autorefs
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: ["."]
          options:
            docstring_style: numpy
            docstring_options:
              warn_unknown_params: false
              warn_missing_types: false
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            filters: ["!^_"]
            show_signature_annotations: false
            separate_signature: true
            heading_level: 2
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
nav:
  - Home: index.md
  - Tutorial: tutorial.md
  - Conventions: conventions.md
  - Physics: physics.md
  - Optimal control: optimal-control.md
  - Validation: validation.md
  - Bibliography: bibliography.md
  - API reference:
      - Overview: api/index.md
      - Models: api/models.md
      - Terrain and traversability: api/terrain.md
      - Problems, limits and results: api/problems.md
      - Solvers: api/solvers.md
      - Planners: api/planners.md
      - Studies: api/studies.md
      - Problem files: api/io.md
      - Parameters and presets: api/params.md
