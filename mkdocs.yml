site_name: sfc-viewer
site_description: Online obstacle evasion with space-filling curves, live in the browser and headless at scale
docs_dir: docs
site_dir: site
strict: true
use_directory_urls: false  # the built site opens from file:// as well as from a server
theme:
  name: material
  font: false  # no Google Fonts: nothing in the built site calls out to the internet
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
  palette:
    - scheme: default
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
hooks:
  - docs/hooks.py  # the CLI reference, generated from the argparse parsers at build time
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: ["."]
          options:
            show_source: false
            show_root_heading: true
            heading_level: 2
            members_order: source
            docstring_style: google
nav:
  - Home: index.md
  - User guide:
      - The viewer: guide/viewer.md
      - Editing a map: guide/editing.md
      - Files and uploads: guide/files.md
      - The lesson and recordings: guide/lesson.md
      - Share a run: guide/share.md
      - Several agents: guide/agents.md
      - Obstacles that change: guide/changing-maps.md
      - 3D voxels: guide/voxels.md
      - Trajectories: guide/trajectories.md
      - Maps from files: guide/maps.md
      - Mosaics: guide/mosaics.md
      - Tight spaces: guide/sensing.md
      - Strategies and experiments: guide/experiments.md
      - Test cases and check: guide/test-cases.md
      - A class server: guide/class.md
      - Command line: guide/cli.md
      - Every feature on every map: guide/map-kinds.md
  - Reference:
      - Scenario format: scenarios.md
      - CLI reference: reference/cli.md
      - sfc_core API: reference/api.md
  - The algorithm: algorithm.md
  - Performance: performance.md
  - Security and limits: security.md
  - The code: architecture.md
exclude_docs: |
  hooks.py
  scenario_keys.py
  __pycache__/
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
