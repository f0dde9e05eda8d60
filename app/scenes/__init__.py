"""Uploaded glTF scenes: upload (media type, streaming, hashing) -> inspect (validation in a
child process) -> store (content-addressed, LRU, pins) -> summary; `service` ties them
together for app/routes/scenes.py and checks requests naming `scene.gltf`; `source` is the
SceneSource the render workers read files through."""
