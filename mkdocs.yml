site_name: drillstring
site_description: Coupled drillstring vibrations (stick–slip, bit bounce, whirl, wall impacts) with active control
docs_dir: docs
site_dir: site
strict: true
theme:
  name: mkdocs
nav:
  - Home: index.md
  - Installation: install.md
  - Command line and API: usage.md
  - Configuration: configuration.md
  - Bring your own controller: controllers.md
  - Manoeuvres and sensors: manoeuvres.md
  - Reinforcement learning (Gymnasium): gym.md
  - The plant as an FMU: fmu.md
  - Tutorials: notebooks.md
  - Studies and safe maps: studies.md
  - Limits and failure modes: limits.md
  - The model: model.md
  - The integrator: integrator.md
  - Performance: performance.md
  - API reference: api.md
markdown_extensions:
  - tables
  - toc:
      permalink: true
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [python]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            members_order: source
            filters: ["!^_"]
validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn
