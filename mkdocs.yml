# The manual: `make docs` builds it offline into site/ with MkDocs' own theme (no theme
# package, nothing fetched); tests/test_docs_build.py builds it with --strict.
site_name: cubeprobe
site_description: On-demand, seam-free cube-map probes rendered headlessly with OpenGL
docs_dir: docs
site_dir: site
theme:
  name: mkdocs
  # The theme's search would load lunr's scripts; keep the page self-contained.
  highlightjs: false
strict: true
use_directory_urls: false
markdown_extensions:
  - toc:
      permalink: true
  - tables
  - fenced_code
validation:
  nav:
    omitted_files: warn
    not_found: warn
    absolute_links: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn
nav:
  - Overview: index.md
  - The request: request.md
  - Outputs and conventions: outputs.md
  - glTF scenes: gltf.md
  - HDR environment images: images.md
  - Lighting: lighting.md
  - Image-based lighting: ibl.md
  - Service: service.md
  - Batches: batches.md
  - Scale-out: scaleout.md
  - Engines: engines.md
  - Tests and mutants: testing.md
  - Bench: bench.md
