"""Examples the OpenAPI schema shows for materials, lights and objects."""

MATERIAL_EXAMPLE = {
    "color": [0.8, 0.2, 0.2],
    "emissive": [0, 0, 0],
    "roughness": 0.4,
    "metallic": 0.0,
}
LIGHTS_EXAMPLE = [{"type": "directional", "direction": [-0.4, -1.0, -0.3], "intensity": 3.0}]
OBJECTS_EXAMPLE = [
    {"type": "sphere", "center": [0, 1, -3], "radius": 1.0, "material": MATERIAL_EXAMPLE},
    {"type": "plane", "center": [0, 0, 0], "normal": [0, 1, 0], "size": [20, 20]},
]
