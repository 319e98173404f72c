site_name: finemotion
site_description: Adaptive control of robot arms executing fine motion tasks, on Pinocchio
strict: true
docs_dir: docs
theme:
  name: material
  font: false
  features:
    - navigation.sections
plugins:
  - search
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
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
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
  - Bring your own URDF arm: own_arm.md
  - Arm zoo: zoo.md
  - API reference: api.md
