site_name: unicyclist
site_description: Model, design, simulate and verify the controllers of a robotic unicycle with a turntable rider
repo_url: https://example.invalid/unicyclist
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
nav:
  - Getting started: index.md
  - Bring your own robot: own-robot.md
  - Command line: cli.md
  - Firmware on a board: firmware.md
  - Gymnasium environments: gym.md
  - Architecture: architecture.md
  - Flat array layouts: layouts.md
  - Tutorials:
      - Your robot, from parameters to firmware: tutorials/own_robot.py
      - Identifying a robot from its logs: tutorials/identify_from_logs.py
      - Holding still, station keeping at rest: tutorials/station_keeping.py
      - A campaign on a local Dask cluster: tutorials/campaign.py
      - Learning with the Gymnasium environment: tutorials/learning.py
  - API reference:
      - Parameters and states: api/params.md
      - Models and analysis: api/models.md
      - Design: api/design.md
      - Runtime controllers: api/controllers.md
      - Simulation: api/sim.md
      - Studies: api/studies.md
      - Verification: api/verify.md
      - Errors: api/errors.md
plugins:
  - search
  - mkdocs-jupyter:
      # the tutorials are plain-text percent scripts (jupytext), executed at every build
      include: ["tutorials/*.py"]
      execute: true
      allow_errors: false
      include_source: true
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            members_order: source
            filters: ["!^_"]
            show_if_no_docstring: false
markdown_extensions:
  - admonition
  - pymdownx.highlight
  - pymdownx.superfences
  - toc:
      permalink: true
