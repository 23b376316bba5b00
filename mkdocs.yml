site_name: anticipate
site_description: >-
  Auto-teaching vs anticipatory (AAA: Action, Anticipation, Adaptation) neural controllers
  on a simulated Khepera: the PPSN 2004 study, reproduced in full and fast.
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  _griffe/

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - navigation.indexes
    - content.code.copy
    - search.highlight
  palette:
    - scheme: default
      primary: indigo
      accent: indigo

extra_css:
  - stylesheets/extra.css

nav:
  - Home: index.md
  - Tutorial: tutorial.md
  - How-to guides:
      - Install, and reach the commands: getting-started.md
      - Run a study, locally or on a cluster: studies.md
      - Search the readings for the paper's numbers: calibration.md
      - Run the steps from Python: python.md
      - Step many robots a call (vector env): vector-env.md
      - "Watch a life: monitor, animate": monitor.md
      - "Extend: a controller, a task, an optimizer":
          - extending/index.md
          - A controller: extending/controller.md
          - A task: extending/task.md
          - An optimizer: extending/optimizer.md
          - An executor: extending/executor.md
          - A preset: extending/preset.md
          - A kernel-selecting setting: extending/kernels.md
  - Reference:
      - Commands: commands.md
      - Settings: settings.md
      - What a run writes: outputs.md
      - The Gymnasium environment: env.md
      - Examples: examples.md
      - IR sensors: sensors.md
      - Reliability: hardening.md
      - API:
          - api/index.md
          - anticipate.sim: api/sim.md
          - anticipate.config: api/config.md
          - anticipate.controllers: api/controllers.md
          - anticipate.tasks: api/tasks.md
          - anticipate.kernel: api/kernel.md
          - anticipate.evolution: api/evolution.md
          - anticipate.protocol: api/protocol.md
          - anticipate.studies: api/studies.md
          - anticipate.calibration: api/calibration.md
          - anticipate.viz: api/viz.md
          - anticipate.envs: api/envs.md
          - anticipate.files, anticipate.data: api/files.md
  - Explanation:
      - The protocol as run: protocol.md
      - Assumptions: assumptions.md
      - Determinism and resume: determinism.md
      - How it is fast: speed.md
      - The kernels against the machine: performance.md
  - Results:
      - results/index.md
      - "Does the paper reproduce? Claim by claim": reproduction.md
      - Paper scale (11 runs): results/paper.md
      - paper-100 (100 runs): results/paper-100.md
      - One assumption at a time: results/assumptions.md
      - The assumptions together: results/interactions.md
      - The closest reading at fresh seeds: results/closest-reading.md
      - The calibration search: results/calibration.md
      - The pre-registered confirmation: results/confirmation.md
      - The sensitivity map: results/sensitivity.md
      - AAA variants and a recurrent net: results/variants.md
      - Other tasks: results/tasks.md
      - Other optimizers: results/optimizers.md

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            extensions:
              - docs/_griffe/rst_docstrings.py:RstDocstrings
            docstring_style: sphinx
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            heading_level: 2
            members_order: source
            filters: ["!^_"]
            show_signature_annotations: true
            separate_signature: true
            signature_crossrefs: false
            show_symbol_type_heading: true
            show_symbol_type_toc: true
            merge_init_into_class: true
            show_if_no_docstring: false
            show_submodules: false

markdown_extensions:
  - admonition
  - attr_list
  - def_list
  - md_in_html
  - tables
  - footnotes
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.highlight:
      anchor_linenums: true
  - pymdownx.inlinehilite
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true
