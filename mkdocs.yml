# The documentation site: `make docs` builds it into site/ in strict mode (a broken link or
# reference fails the build); `make test` runs that build.
site_name: mm_casadi
site_description: Input-output decoupling control of nonholonomic mobile manipulators on CasADi
docs_dir: docs
exclude_docs: |
  hooks.py
site_dir: site
strict: true
theme:
  name: material
  features: [navigation.sections, navigation.top, content.code.copy]
hooks:
  - docs/hooks.py
plugins:
  - search
  - mkdocs-jupyter:
      execute: false          # rendered from the outputs stored by `make notebooks`
      include_source: true
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            heading_level: 2
            merge_init_into_class: true
            show_signature_annotations: false
            filters: ["!^_"]
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
nav:
  - Home: index.md
  - Getting started: getting_started.md
  - Tutorials:
      - The paper, reproduced: tutorials/paper_reproduction.ipynb
      - Workspace regularity: tutorials/workspace_regularity.ipynb
      - The robot gallery: tutorials/robot_gallery.ipynb
      - Robustness: tutorials/robustness.ipynb
      - Sampled-data control: tutorials/sampled_data.ipynb
      - Steerable platforms: tutorials/steerable_platforms.ipynb
      - Optimisation: tutorials/optimisation.ipynb
      - Within the limits: tutorials/limits.ipynb
  - How-to guides:
      - Your robot (DH, URDF, outputs): how-to/your_robot.md
      - Scenario files: how-to/scenario_files.md
      - Scenario file reference: how-to/scenario_reference.md
      - The command line: how-to/command_line.md
      - The C API: how-to/c_api.md
      - Sampled-data deployment: how-to/sampled_data.md
      - Optimisation: how-to/optimisation.md
  - Explanation:
      - Conventions and the printed paper: explanation/conventions.md
      - The regularity policy: explanation/regularity.md
      - Platform classes (steerable): explanation/steerable.md
      - Decoupling within the limits: explanation/limits.md
      - Robustness: explanation/robustness.md
  - Reference:
      - Top level (mm_casadi): reference/api.md
      - Subpackages: reference/subpackages.md
      - Errors: reference/errors.md
  - Benchmarks: benchmarks.md
  - Changelog: changelog.md
