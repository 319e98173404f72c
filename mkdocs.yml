site_name: finemotion
site_description: Adaptive control of robot arms executing fine motion tasks, on Pinocchio
strict: true
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
docs_dir: docs
theme:
  name: material
  font: false
  features:
    - navigation.sections
    - navigation.indexes
    - content.code.copy
plugins:
  - search
  - autorefs
  - mkdocs-jupyter:
      execute: false
      include_source: true
  - mkdocstrings:
      handlers:
        python:
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            heading_level: 3
            merge_init_into_class: true
extra_css:
  - stylesheets/extra.css
hooks:
  - docs_hooks.py
exclude_docs: |
  *.py
markdown_extensions:
  - admonition
  - attr_list
  - md_in_html
  - tables
  - toc:
      permalink: true
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.highlight:
      anchor_linenums: false
  - pymdownx.inlinehilite
  - pymdownx.superfences
nav:
  - Getting started: index.md
  - Concepts:
      - Robot and parameters: concepts/robot.md
      - Surfaces and the constraint: concepts/surfaces.md
      - The joint-space decomposition: concepts/decomposition.md
      - Controllers: concepts/controllers.md
      - Identification and consistent adaptation: concepts/identification.md
      - Stabilizers: concepts/stabilizers.md
      - Plants and simulation: concepts/simulation.md
      - The compiled step: concepts/compiled.md
      - The MuJoCo plant: concepts/mujoco.md
      - Sensing, actuation and friction: concepts/hardware.md
      - Results and metrics: concepts/results.md
      - Visualization: concepts/visualization.md
      - Scenario files: concepts/scenarios.md
      - Robustness campaigns: concepts/campaigns.md
  - Theory: theory.md
  - Examples:
      - Paper reproduction: notebooks/01_paper_reproduction.ipynb
      - Any URDF arm: notebooks/02_any_urdf_arm.ipynb
      - A custom surface: notebooks/03_custom_surface.ipynb
      - Learning an unknown tool: notebooks/04_unknown_tool.ipynb
  - Reproducing the paper:
      - Choices and findings: reproduction.md
      - The report of a run: report/report.md
      - "The paper's claim at scale, sampled": campaigns/paper_claim/report.md
      - "The paper's claim at scale, continuous": campaigns/paper_claim_continuous/report.md
  - On real hardware:
      - What the hardware does to the claim: real_hardware.md
      - "The campaign's report": campaigns/paper_claim_realistic/report.md
      - Run on a Franka: franka.md
  - Bring your own URDF arm: own_arm.md
  - Arm zoo: zoo.md
  - API reference:
      - api/index.md
      - Robot and dynamics: api/robot.md
      - Surfaces and the constraint: api/surfaces.md
      - Trajectories: api/trajectories.md
      - Controllers and gain design: api/controllers.md
      - Stabilizers: api/stabilizers.md
      - Plants, simulation and results: api/simulation.md
      - Sensing and actuation: api/hardware.md
      - Driving an arm: api/arms.md
      - Identification: api/identification.md
      - Studies and campaigns: api/studies.md
      - Plots and animations: api/plotting.md
      - Errors and warnings: api/errors.md
