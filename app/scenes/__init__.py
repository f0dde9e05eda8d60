"""Uploaded glTF scenes: upload (glTF media types and magic bytes for the shared path in
app/uploads) -> inspect (validation in a child process) -> store (content-addressed, LRU,
pins) -> summary; `service` ties them together for app/routes/scenes.py and checks requests
naming `scene.gltf`; `source` is the SceneSource the render workers read files through."""
