site_name: romexp
site_description: Flow-aware path planning for a balloon that steers by altitude
docs_dir: docs
site_dir: site
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy

nav:
  - Home: index.md
  - Configuration: configuration.md
  - Planning and actuation: planning.md
  - Estimation: estimation.md
  - Data: data.md
  - Agent API: agent.md
  - Balloon Learning Environment: ble.md
  - Sweeps and MLflow: sweeps-mlflow.md
  - Scaling out: cluster.md
  - Benchmarks and reproducibility: benchmarks.md
  - Paths: paths.md
  - Outputs: outputs.md
  - Errors: errors.md
  - API reference:
      - api/index.md
      - romexp.agent: api/agent.md
      - romexp.planners: api/planners.md
      - romexp.estimators: api/estimators.md
      - romexp.rom: api/rom.md
      - romexp.sim: api/sim.md
      - romexp.data: api/data.md
      - romexp.ble: api/ble.md
      - romexp.errors: api/errors.md
      - romexp.interfaces: api/interfaces.md
      - romexp.conventions: api/conventions.md

markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            # the docstrings are prose (no Args:/Returns: sections): render them as written
            docstring_style: null
            show_source: false
            show_root_heading: false
            show_root_full_path: true
            heading_level: 2
            members_order: source
            filters: ["!^_"]
            show_signature_annotations: true
            separate_signature: true
