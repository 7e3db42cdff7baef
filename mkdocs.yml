# The documentation site: the guides in docs/ and an API reference built from the docstrings
# (numpydoc style) by mkdocstrings. `make docs` builds it into site/; make test builds it too
# (tests/package/test_docs.py::test_api_reference_builds), in strict mode: a broken reference fails.
site_name: filterplan
site_description: Planners as filters - near-optimal corridor plans, symbolic export, plan manager
docs_dir: docs
site_dir: site
strict: true
theme:
  name: mkdocs
nav:
  - Home: index.md
  - Guides:
      - Architecture: architecture.md
      - Corridor plans: corridors.md
      - Maps: maps.md
      - Task planners: symbolic.md
      - Missions: missions.md
      - Plan manager: plan_manager.md
      - Robotics: robotics.md
      - Benchmarks: benchmarks.md
      - Results: results.md
  - API reference:
      - filterplan: api/index.md
      - filterplan.maps: api/maps.md
      - filterplan.navigation: api/navigation.md
      - filterplan.corridors: api/corridors.md
      - filterplan.symbolic: api/symbolic.md
      - Data and errors: api/resources.md
exclude_docs: |
  notebooks/
validation:
  # the guides link into the repository (src/, ../shared): those are not pages of the site
  omitted_files: info
  absolute_links: info
  unrecognized_links: info
  anchors: info
  links:
    not_found: info
    absolute_links: info
    unrecognized_links: info
    anchors: info
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_submodules: false
            members_order: source
            filters: ["!^_"]
            merge_init_into_class: true
            show_signature_annotations: true
            separate_signature: true
