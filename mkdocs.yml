site_name: dea
site_description: Model, identify and control dielectric elastomer actuators (user guide and API reference)
docs_dir: docs

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: ["."]
          options:
            docstring_style: numpy
            show_source: false
            members_order: source
            show_root_heading: true
            show_signature_annotations: true
            separate_signature: true
            merge_init_into_class: true
            filters: ["!^_"]

markdown_extensions:
  - admonition
  - pymdownx.superfences
  - pymdownx.snippets:
      check_paths: true
  - pymdownx.highlight
  - toc:
      permalink: true

nav:
  - Home: index.md
  - Tutorials:
      - Identify your DEA from a CSV: tutorials/identify-from-csv.md
      - Tune, track and read the figures: tutorials/tune-and-track.md
      - From the simulator to a real rig: tutorials/to-a-real-rig.md
      - Reproduce the paper: tutorials/reproduce-the-paper.md
  - User guide:
      - Python API: guide/python.md
      - "Experiments: sweep, sinusoid": guide/experiments.md
      - Identification: guide/identification.md
      - Control and tracking: guide/control.md
      - The critical triangle slope: guide/slope.md
      - "Pull-in: the electromechanical instability": guide/stability.md
      - Reproducing the paper: guide/reproduce.md
      - Configs: guide/configs.md
      - The plant profiles: guide/profiles.md
      - The rig and real hardware: guide/rig.md
      - Run files: guide/runfiles.md
      - The live view: guide/live.md
      - Faults and limits: guide/faults.md
      - Numerics and benchmarks: guide/numerics.md
  - Validation: validation.md
  - Architecture: architecture.md
  - "Extending: terms and controllers": extending.md
  - CLI reference: reference/cli.md
  - Config reference: reference/config.md
  - API reference:
      - Top level (dea_cli): api/index.md
      - Model: api/model.md
      - Signals: api/signals.md
      - Rig: api/rig.md
      - Backends: api/backends.md
      - Simulation: api/sim.md
      - Identify: api/identify.md
      - Control: api/control.md
      - Config: api/config.md
      - Workflows: api/workflows.md
      - I/O: api/io.md
      - Results: api/results.md
      - Live view: api/live.md
      - Report: api/report.md
not_in_nav: |
  reference/floors.md
