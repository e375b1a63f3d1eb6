# The documentation site: `pip install -c constraints.txt -e '.[docs]'`, then `mkdocs serve`
# (a live preview) or `mkdocs build --strict` (into site/; tests/test_docs_site.py runs it).
site_name: bimanual
site_description: >-
  Human-robot collaborative bimanual manipulation on a virtual iCub: a leader arm driven by a
  human, a follower arm under fuzzy-tuned PD + feed-forward control.
docs_dir: docs
site_dir: site
strict: true

# Broken links and anchors fail the build, not only missing pages.
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

# docs/results/ holds the results files that scripts/render_docs.py reads, not pages.
exclude_docs: |
  results/

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.suggest

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  # The docstrings' equations (:math:`...` and .. math::, turned into $...$ by
  # scripts/griffe_sphinx_roles.py), typeset by MathJax in the browser.
  - pymdownx.arithmatex:
      generic: true

extra_javascript:
  - javascripts/mathjax.js
  - https://unpkg.com/mathjax@3/es5/tex-mml-chtml.js

# Inline HTML comments (the number markers) stashed before the link patterns read them.
hooks:
  - scripts/mkdocs_hooks.py

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_submodules: true
            show_root_heading: false
            show_source: false
            members_order: source
            filters: ["!^_"]
            # Constants are documented by their name, value and the comments around them.
            show_if_no_docstring: true
            merge_init_into_class: true
            separate_signature: true
            show_signature_annotations: true
            show_symbol_type_heading: true
            heading_level: 2
            # The docstrings' Sphinx roles and math as Markdown, links and MathJax.
            extensions:
              - scripts/griffe_sphinx_roles.py:SphinxRoles

nav:
  - Home: index.md
  - Results:
      - The reproduction: reproduction.md
      - The realistic follower: realistic.md
      - Baselines: baselines.md
      - Cross-check: crosscheck.md
  - Use:
      - Teleoperation: teleop.md
      - Operators: operators.md
      - Research use: research.md
      - Sweeps and tuning: sweeps.md
      - Learning: learning.md
  - Inside:
      - Controllers: controllers.md
      - Architecture: architecture.md
      - Design: design.md
      - Sources: sources.md
      - Tests and benchmarks: benchmarks.md
  - API reference:
      - api/index.md
      - bimanual: api/core.md
      - bimanual.commands: api/commands.md
      - bimanual.control: api/control.md
      - bimanual.backends: api/backends.md
      - bimanual.envs: api/envs.md
      - bimanual.experiments: api/experiments.md
      - bimanual.fuzzy: api/fuzzy.md
      - bimanual.ik: api/ik.md
      - bimanual.metrics: api/metrics.md
      - bimanual.operator: api/operator.md
      - bimanual.report: api/report.md
      - bimanual.robot: api/robot.md
      - bimanual.scenario: api/scenario.md
      - bimanual.scene: api/scene.md
      - bimanual.sim: api/sim.md
      - bimanual.teleop: api/teleop.md
      - bimanual.tick: api/tick.md
