"""KHR_materials_variants: the file's variant names, and a primitive's material for one."""

from __future__ import annotations

from .jsonpath import Obj, array, as_index, extension, obj, string
from .model import GltfError

EXT = "KHR_materials_variants"


def _ext_path(path: str) -> str:
    return f"{path}.extensions.{EXT}" if path else f"extensions.{EXT}"


def variant_names(doc: Obj) -> list[str]:
    """The names in the file's `extensions.KHR_materials_variants.variants`, in order."""
    ext = extension(doc, EXT, "")
    if ext is None:
        return []
    where = _ext_path("")
    names = []
    for i, raw in enumerate(array(ext, "variants", where)):
        names.append(string(obj(raw, f"{where}.variants[{i}]"), "name", f"{where}.variants[{i}]"))
    return names


def variant_index(doc: Obj, name: str) -> int:
    """The index of the variant `name`; a GltfError naming the file's variants otherwise."""
    names = variant_names(doc)
    if not names:
        raise GltfError(_ext_path(""), f"the file has no material variants (asked for {name!r})")
    if name not in names:
        listed = ", ".join(repr(n) for n in names)
        raise GltfError(_ext_path(""), f"no variant named {name!r}: the file has {listed}")
    return names.index(name)


def mapped_material(
    prim: Obj, where: str, variant: int, n_variants: int, n_materials: int
) -> int | None:
    """The material the primitive's mappings give `variant`; None: keep its own."""
    ext = extension(prim, EXT, where)
    if ext is None:
        return None
    ep = _ext_path(where)
    for j, raw in enumerate(array(ext, "mappings", ep)):
        mp = f"{ep}.mappings[{j}]"
        mapping = obj(raw, mp)
        listed = array(mapping, "variants", mp)
        indices = [
            as_index(v, n_variants, f"{mp}.variants[{k}]", "variants") for k, v in enumerate(listed)
        ]
        material = as_index(mapping.get("material"), n_materials, f"{mp}.material", "materials")
        if variant in indices:
            return material
    return None


def check_mappings(doc: Obj, n_materials: int) -> None:
    """Every primitive's mappings point at existing variants and materials (upload time)."""
    n_variants = len(variant_names(doc))
    for m, mesh in enumerate(array(doc, "meshes", "")):
        prims = array(obj(mesh, f"meshes[{m}]"), "primitives", f"meshes[{m}]")
        for k, prim in enumerate(prims):
            where = f"meshes[{m}].primitives[{k}]"
            mapped_material(obj(prim, where), where, -1, n_variants, n_materials)
