site_name: fqi-mujoco
site_description: Fuzzy Q-iteration as a MuJoCo / dm_control benchmark
repo_url: https://github.com/fqi-mujoco/fqi-mujoco
# The project's pages on GitHub Pages: the sitemap's addresses start here.
site_url: https://fqi-mujoco.github.io/fqi-mujoco/
docs_dir: docs
extra_css:
  - stylesheets/tables.css
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
markdown_extensions:
  - tables
  - admonition
  - md_in_html
  - pymdownx.superfences
  - toc:
      permalink: true
plugins:
  # Identifiers are found whole and by their parts: dots, brackets and quotes separate
  # words (fqi_mujoco.build_model finds build_model), underscores do not.
  - search:
      separator: '[\s\-,:!=\[\]()"`/]+|\.(?!\d)|&[lg]t;'
  - mkdocstrings:
      handlers:
        python:
          paths: ["."]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            heading_level: 2
            # Each type in a signature and in an entry's Args/Returns links to that type's
            # own entry, as Stable-Baselines3's and Gymnasium's references do.
            separate_signature: true
            show_signature_annotations: true
            signature_crossrefs: true
            merge_init_into_class: true
            docstring_options:
              warn_unknown_params: false
              warn_missing_types: false
validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: info
    unrecognized_links: info
exclude_docs: |
  hooks/
  results/data/
nav:
  - Home: index.md
  - Install: install.md
  - Tutorials:
      - Reproduce the paper: tutorials/reproduce.md
      - The arm as a dm_control and Gymnasium environment: tutorials/environments.md
      - Solve your own MuJoCo model: tutorials/own-model.md
      - Enter your own controller: tutorials/own-controller.md
      - Add a task: tutorials/add-a-task.md
  - Tasks:
      - The two-link arm: tasks/two_link_arm-stabilize.md
      - pendulum/swingup: tasks/pendulum-swingup.md
      - cartpole/balance: tasks/cartpole-balance.md
      - cartpole/swingup: tasks/cartpole-swingup.md
      - point_mass/easy: tasks/point_mass-easy.md
      - acrobot/swingup: tasks/acrobot-swingup.md
  - Gallery: gallery/index.md
  - The reproduction: reproduction.md
  - How the planners work: planners.md
  - Results:
      - Benchmark: results/benchmark.md
      - The planners' results: results/planners.md
      - Robustness: results/robustness.md
      - Consistency: results/consistency.md
      - Leaderboard: results/leaderboard.md
      - Tuning: results/tuning.md
  - Performance: performance.md
  - Reference:
      - The command line: reference/command-line.md
      - The Python API: reference/api.md
      - File formats: reference/formats.md
  - Questions and troubleshooting: faq.md
  - Development: development.md
  - Changelog: changelog.md
  - Citation: citation.md
