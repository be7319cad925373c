# The documentation site: `pip install -e ".[docs]"`, then `mkdocs serve` (or `mkdocs build
# --strict`, as CI runs it). The pages are plain Markdown in docs/, readable on GitHub as well.
site_name: nhfmu
site_description: The non-holonomic visco-elastic column of Cazzolli, Dal Corso & Bigoni as FMUs
docs_dir: docs
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight
markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            heading_level: 2
            filters: ["!^_"]
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Using the FMUs in your tool:
      - Host by host: using-the-fmus.md
      - The documentation inside each FMU: fmu-documentation.md
  - Scripting co-simulations with fmpy: cosimulation.md
  - Linear analysis and control design:
      - State space and LQR: linear-analysis.md
      - The closed loop as FMUs and an SSP: closed-loop.md
  - Reproducing the paper:
      - Figure by figure: reproducing-the-paper.md
      - The gallery of a full run: figures/gallery.md
  - Physics: physics.md
  - Performance:
      - Benchmarks: performance.md
      - Simulating many bars: large-n-simulation.md
      - Analysing long chains: large-n-analysis.md
  - Reliability: reliability.md
  - Troubleshooting: troubleshooting.md
  - Architecture and contributing: architecture.md
  - The nhfmu command: command-line.md
  - API reference:
      - nhfmu.physics: api/physics.md
      - nhfmu.analysis: api/analysis.md
      - nhfmu.linear: api/linear.md
      - nhfmu.fmu: api/fmu.md
      - nhfmu.fmu.core: api/fmu-core.md
      - nhfmu.fmu.stepping: api/fmu-stepping.md
      - nhfmu.fmu.python: api/fmu-python.md
      - nhfmu.fmu.native: api/fmu-native.md
      - nhfmu.fmu.building: api/fmu-building.md
      - nhfmu.fmu.hosting: api/fmu-hosting.md
      - nhfmu.scenarios: api/scenarios.md
      - nhfmu.figures: api/figures.md
      - nhfmu.errors: api/errors.md
