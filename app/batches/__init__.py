"""Batch probes: many render requests sharing one scene, run as a durable job.

Pipeline, module by module:
  spec (the body's envelope) -> expand (validate every item exactly like POST /cubemap, grid
  positions, keys) -> db (SQLite: batches and items) -> runner (items through the same
  RenderService, a few at a time, at batch priority) -> hub (progress to SSE listeners) ->
  archive (streaming ZIP + manifest from the store).

`wiring.install(app, settings, service)` is the only entry point the app calls. This package
file stays import-light: the client and the CLI import parts of it without FastAPI.
"""
