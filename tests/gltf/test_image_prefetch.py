"""Issue 20, faster uploads: a file's images are decoded in threads ahead of their use, with
the arrays and the errors of decoding each as it is used: a broken image no material uses
still imports (and fails validation, which reads every image), a broken image a material
uses fails naming it."""

from __future__ import annotations

import numpy as np
import pytest

from renderer.gltf import GltfError, import_gltf, inspect_gltf
from renderer.gltf import images as gltf_images
from tests.gltf.builder import GltfBuilder, png_bytes, quad_arrays


def textured(broken_used: bool, broken_unused: bool) -> bytes:
    b = GltfBuilder()
    rng = np.random.default_rng(7)
    pictures = [rng.integers(0, 256, (16 + 8 * i, 24, 4), dtype=np.uint8) for i in range(3)]
    idx = [b.add_image(p) for p in pictures]
    truncated = png_bytes(pictures[0])[:60]
    if broken_used:
        idx[1] = b.add_image(truncated)
    spare = b.add_image(truncated if broken_unused else png_bytes(pictures[2]))
    tex = [b.add_texture(i) for i in (*idx, spare)]
    mat = b.add_material(
        base_color_texture=b.tex(tex[0]),
        metallic_roughness_texture=b.tex(tex[1]),
        emissive_texture=b.tex(tex[2]),
        emissive=(1.0, 1.0, 1.0),
    )
    b.add_material(base_color_texture=b.tex(tex[3]))  # no primitive uses it
    pos, uv, ind = quad_arrays(1.0, 1.0)
    b.add_node(mesh=b.add_mesh([b.primitive(pos, ind, uv0=uv, material=mat)]), root=True)
    return b.glb()


def test_prefetched_images_are_those_decoded_one_by_one(monkeypatch: pytest.MonkeyPatch) -> None:
    data = textured(False, False)
    ahead = import_gltf(data)
    decoded: list[int] = []
    real = gltf_images._decoded
    monkeypatch.setattr(gltf_images, "_decoded", lambda im: decoded.append(1) or real(im))
    monkeypatch.setattr(gltf_images, "prefetch", lambda *a: None)
    one_by_one = import_gltf(data)
    assert decoded  # the sequential path really decoded
    assert len(ahead.images) == len(one_by_one.images) == 3
    for a, b in zip(ahead.images, one_by_one.images, strict=True):
        assert a.dtype == b.dtype and np.array_equal(a, b)


def test_prefetch_decodes_in_threads(monkeypatch: pytest.MonkeyPatch) -> None:
    import threading

    threads: set[str] = set()
    real = gltf_images._decoded

    def where(im: object) -> np.ndarray:
        threads.add(threading.current_thread().name)
        return real(im)  # type: ignore[arg-type]

    monkeypatch.setattr(gltf_images, "_decoded", where)
    import_gltf(textured(False, False))
    assert threads and threading.main_thread().name not in threads


def test_a_broken_image_no_material_uses_still_imports() -> None:
    data = textured(False, True)
    assert len(import_gltf(data).images) == 3
    with pytest.raises(GltfError) as err:
        inspect_gltf(data)
    assert err.value.path == "images[3]" and "decodable" in err.value.message


def test_a_broken_image_in_use_fails_naming_it() -> None:
    with pytest.raises(GltfError) as err:
        import_gltf(textured(True, False))
    assert err.value.path == "images[3]" and "decodable" in err.value.message
