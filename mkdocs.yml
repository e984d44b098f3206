# The documentation site: `bash tools/docs.sh` (tests/run.sh runs it) builds it into
# target/site with every warning an error (broken links, missing anchors, pages left out
# of the nav, notebooks whose cells fail). The pages are docs/*.md; BENCHMARKS.md and
# RELIABILITY.md at the repository root are included, not copied (docs/benchmarks.md).
#
# A new page: put it in docs/ and add one line under the section it belongs to below (a page
# in docs/ that the nav does not list fails the build, so none is forgotten).
site_name: ReflexStance
site_description: Human stance held by delayed stretch reflexes, as FMI 2.0 / 3.0 FMUs, a native analysis and a Python package
docs_dir: docs
site_dir: target/site
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
  palette:
    scheme: default
  # The system's fonts: the site loads nothing from elsewhere (it is read offline too).
  font: false

nav:
  - Getting started: index.md
  - The model:
      - Equations and readings of Appendix A: model.md
      - Parameters: parameters.md
  - The FMUs:
      - FMI 2.0 and 3.0: fmus.md
      - Coupling ReflexAnkle with a body: coupling.md
      - Bodies from MuJoCo and OpenSim: bodies.md
      - Every platform, one FMU; the wheels: platforms.md
  - Analysis:
      - Stability and bifurcations: analysis.md
      - Limit cycles (clonus): cycles.md
      - The paper's numbers and ours: validation.md
  - Experiments:
      - Experiments, coupling and sweeps: experiments.md
      - Results as tables: tables.md
      - Identifying the reflexes from a recorded sway: identification.md
  - Notebooks:
      - A push and the stability chart: notebooks/push_and_chart.ipynb
      - A (kp, kv) sweep with the Hopf and fold curves: notebooks/gain_sweep.ipynb
      - ReflexAnkle on a body written in Python: notebooks/ankle_on_a_body.ipynb
  - Python API: api.md
  - Benchmarks: benchmarks.md
  - Reliability: reliability.md

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

markdown_extensions:
  - tables
  - admonition
  - attr_list
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.snippets:
      # docs/benchmarks.md and docs/reliability.md include the root's files from here.
      base_path: ["."]
      check_paths: true

plugins:
  - search
  - mkdocs-jupyter:
      # Executed at every build; a cell that raises fails it.
      execute: true
      allow_errors: false
      include_source: true
      ignore_h1_titles: true
      # Executed afresh every build: a cache keyed on the notebook would hide a broken package.
      cache: false
  - mkdocstrings:
      handlers:
        python:
          paths: [python]
          options:
            docstring_style: null
            show_source: false
            show_root_heading: true
            heading_level: 2
            members_order: source
            filters: ["!^_"]
