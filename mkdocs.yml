site_name: forcechain
site_description: Exact equilibrium of rigid disc packings on a disordered triangular lattice (Ouaguenouni & Roux)
docs_dir: docs
site_dir: site
theme:
  name: readthedocs
  navigation_depth: 3
strict: true
hooks:
  - docs/hooks.py
exclude_docs: |
  hooks.py
  results/
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
nav:
  - Home: index.md
  - Install: install.md
  - Quick start: quickstart.md
  - Theory and conventions: theory.md
  - How-to:
      - Solve one sample: howto/solve.md
      - Any packing, and FCC in 3-D: howto/packings.md
      - "The FCC model's constants (a study)": howto/fcc-study.md
      - Follow a load path: howto/path.md
      - "Elastic contacts: soft to rigid": howto/elastic.md
      - Run a campaign (local or Dask): campaigns.md
      - Reproduce the paper: howto/reproduce.md
      - "Reproduction: results and timings": reproduction.md
      - Response to a point force: howto/response.md
      - Plot from Python: howto/plotting.md
      - Export to ParaView: howto/paraview.md
  - Benchmarks: benchmarks.md
  - Changelog: changelog.md
  - API reference: api.md
  - Cite: cite.md
markdown_extensions:
  - toc:
      permalink: true
  - admonition
  - tables
  - fenced_code
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            # the codebase writes "name : description" without numpydoc types; don't warn on that
            docstring_options:
              warn_unknown_params: false
              warn_missing_types: false
            show_source: false
            show_root_heading: true
            heading_level: 2
            members_order: source
            show_if_no_docstring: false
            filters: ["!^_"]
