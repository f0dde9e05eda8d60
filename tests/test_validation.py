"""Issue 2, check 6: bad requests raise validation errors that name the field; the CLI prints
them and exits 2."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from pydantic import ValidationError

from renderer.limits import RenderLimits
from renderer.validate import error_lines, validate_request

TRI = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]
SPHERE = {"type": "sphere", "center": [0, 0, -3], "radius": 1}
SKY = {"type": "sky"}
SUN = {"type": "directional", "name": "sun", "direction": [0, -1, 0]}

BAD = {
    "size 0": ({"size": 0}, "size"),
    "size 1 with fov": ({"size": 1}, "size"),
    "size 1e9": ({"size": 10**9}, "size"),
    "size abc": ({"size": "abc"}, "size"),
    "size as a string": ({"size": "64"}, "size"),
    "nan exposure": ({"exposure": float("nan")}, "exposure"),
    "inf in position": ({"position": [0, float("inf"), 0]}, "position[1]"),
    "nan in a light": (
        {"scene": {"lights": [{"type": "point", "position": [0, float("nan"), 0]}]}},
        "scene.lights[0].position[1]",
    ),
    "inf in a mesh": (
        {
            "scene": {
                "objects": [
                    {
                        "type": "mesh",
                        "positions": [[0, 0, 0], [1, 0, 0], [0, float("-inf"), 0]],
                        "indices": [[0, 1, 2]],
                    }
                ]
            }
        },
        "scene.objects[0].positions[2][1]",
    ),
    "negative radius": (
        {"scene": {"objects": [{**SPHERE, "radius": -1}]}},
        "scene.objects[0].radius",
    ),
    "index out of range": (
        {"scene": {"objects": [{"type": "mesh", "positions": TRI, "indices": [[0, 1, 3]]}]}},
        "scene.objects[0].indices[0][2]",
    ),
    "unknown top-level field": ({"colour": 1}, "colour"),
    "unknown nested field": (
        {"scene": {"objects": [{**SPHERE, "mass": 3}]}},
        "scene.objects[0].mass",
    ),
    "too many objects": ({"scene": {"objects": [SPHERE] * 10_001}}, "scene.objects"),
    "near past far": ({"near": 10, "far": 5}, "far"),
    "rgba16f png": ({"pixel": "rgba16f"}, "pixel"),
    "mipmaps png": ({"mipmaps": True}, "mipmaps"),
    "layout with ktx2": ({"format": "ktx2", "layout": "equirect"}, "layout"),
    "samples 2": ({"samples": 2}, "samples"),
    "zero normal": (
        {"scene": {"objects": [{"type": "plane", "normal": [0, 0, 0]}]}},
        "scene.objects[0].normal",
    ),
    "bad background": ({"scene": {"background": {"type": "sunset"}}}, "scene.background"),
    "samples true": ({"samples": True}, "samples"),
    "turbidity 11": (
        {"scene": {"background": {"type": "sky", "turbidity": 11}}},
        "scene.background.turbidity",
    ),
    "sun below the horizon": (
        {"scene": {"background": {"type": "sky", "sun_elevation": -5}}},
        "scene.background.sun_elevation",
    ),
    "sun angles and direction": (
        {"scene": {"background": {**SKY, "sun_azimuth": 10, "sun_direction": [0, -1, 0]}}},
        "scene.background.sun_direction",
    ),
    "sun direction and light": (
        {
            "scene": {
                "background": {**SKY, "sun_direction": [0, -1, 0], "sun_light": "sun"},
                "lights": [SUN],
            }
        },
        "scene.background.sun_light",
    ),
    "sun light unknown": (
        {"scene": {"background": {**SKY, "sun_light": "moon"}, "lights": [SUN]}},
        "scene.background.sun_light",
    ),
    "sun light below the horizon": (
        {
            "scene": {
                "background": {**SKY, "sun_light": "sun"},
                "lights": [{**SUN, "direction": [0, 1, 0]}],
            }
        },
        "scene.background.sun_light",
    ),
    "sun direction upwards": (
        {"scene": {"background": {**SKY, "sun_direction": [0.2, 0.5, 0]}}},
        "scene.background.sun_direction",
    ),
    "zero sun direction": (
        {"scene": {"background": {**SKY, "sun_direction": [0, 0, 0]}}},
        "scene.background.sun_direction",
    ),
    "light names twice": ({"scene": {"lights": [SUN, SUN]}}, "scene.lights[1].name"),
    "ground albedo above 1": (
        {"scene": {"background": {"type": "sky", "albedo": [0.3, 1.5, 0.3]}}},
        "scene.background.albedo[1]",
    ),
    "integral float index": (
        {"scene": {"objects": [{"type": "mesh", "positions": TRI, "indices": [[0, 1.0, 2]]}]}},
        "scene.objects[0].indices[0][1]",
    ),
    "zero mesh normal": (
        {
            "scene": {
                "objects": [
                    {
                        "type": "mesh",
                        "positions": TRI,
                        "indices": [[0, 1, 2]],
                        "normals": [[0, 0, 1], [0, 0, 0], [0, 0, 1]],
                    }
                ]
            }
        },
        "scene.objects[0].normals[1]",
    ),
}


def test_a_bad_index_does_not_hide_a_bad_normal_count() -> None:
    mesh = {"type": "mesh", "positions": TRI, "indices": [[0, 1, 5]], "normals": [[0, 0, 1]]}
    with pytest.raises(ValidationError) as info:
        validate_request({"scene": {"objects": [mesh]}})
    fields = {line.split(":")[0] for line in error_lines(info.value)}
    assert {"scene.objects[0].indices[0][2]", "scene.objects[0].normals"} <= fields


@pytest.mark.parametrize("case", BAD, ids=list(BAD))
def test_rejected_with_field_named(case: str) -> None:
    data, field = BAD[case]
    with pytest.raises(ValidationError) as info:
        validate_request(data)
    lines = error_lines(info.value)
    assert any(line.startswith(f"{field}:") for line in lines), lines


def test_nan_and_infinity_in_json_text() -> None:
    for token in ("NaN", "Infinity", "-Infinity"):
        with pytest.raises(ValidationError) as info:
            validate_request(f'{{"size": 8, "exposure": {token}}}')
        assert error_lines(info.value)[0].startswith("exposure")


def test_limits_are_settings(monkeypatch: pytest.MonkeyPatch) -> None:
    small = RenderLimits(max_size=64, max_objects=2, max_triangles=100, max_lights=1)
    with pytest.raises(ValidationError, match="at most 64"):
        validate_request({"size": 65}, small)
    with pytest.raises(ValidationError, match="triangles"):
        validate_request({"scene": {"objects": [SPHERE]}}, small)  # 960 triangles
    monkeypatch.setenv("CUBEPROBE_MAX_SIZE", "32")
    assert RenderLimits().max_size == 32


def test_good_request_with_everything() -> None:
    req = validate_request(
        {
            "size": 16,
            "format": "ktx2",
            "pixel": "rgba16f",
            "mipmaps": True,
            "supercompression": "zstd",
            "samples": 4,
            "scene": {
                "background": {"type": "gradient"},
                "lights": [{"type": "directional", "direction": [0, -2, 0]}],
                "objects": [
                    SPHERE,
                    {"type": "box", "center": [0, 0, 3], "rotation": [0, 0, 0, 2]},
                    {"type": "plane"},
                    {"type": "mesh", "positions": TRI, "indices": [[0, 1, 2]]},
                ],
            },
        }
    )
    assert req.scene.lights[0].direction == (0.0, -1.0, 0.0)  # normalised
    assert req.scene.objects[1].rotation == (0.0, 0.0, 0.0, 1.0)


def run_cli(*args: str, stdin: str | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "renderer.cli", *args],
        input=stdin,
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_cli_prints_errors_and_exits_2(tmp_path) -> None:  # noqa: ANN001
    out = tmp_path / "x.png"
    proc = run_cli("render", "-", "-o", str(out), stdin=json.dumps({"size": 0}))
    assert proc.returncode == 2
    assert "size" in proc.stderr and not out.exists()
    proc = run_cli(
        "render",
        "-",
        "-o",
        str(out),
        stdin='{"scene": {"objects": [{"type": "sphere", "center": [0, 0, 0], "radius": -2}]}}',
    )
    assert proc.returncode == 2 and "scene.objects[0].radius" in proc.stderr
    proc = run_cli("render", "-", "-o", str(out), stdin="{not json")
    assert proc.returncode == 2 and "cannot read" in proc.stderr
    proc = run_cli("render", "--demo", "-o", str(out), "--size", "1")
    assert proc.returncode == 2 and "size" in proc.stderr


def test_cli_renders_scene_file_with_options(tmp_path) -> None:  # noqa: ANN001
    from tests.readers import levels_from_ktx2
    from tests.scenes import markers_scene

    scene = tmp_path / "scene.json"
    scene.write_text(json.dumps(markers_scene()))
    out = tmp_path / "probe.ktx2"
    proc = run_cli(
        "render",
        str(scene),
        "-o",
        str(out),
        "--size",
        "16",
        "--mipmaps",
        "--supercompression",
        "zstd",
    )
    assert proc.returncode == 0, proc.stderr
    levels = levels_from_ktx2(out.read_bytes())
    assert [lv.shape[1] for lv in levels] == [16, 8, 4, 2, 1]
    demo = tmp_path / "demo.png"
    assert run_cli("render", "--demo", "-o", str(demo), "--size", "32").returncode == 0
    assert demo.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_cli_format_follows_the_extension_unless_format_is_given(tmp_path, capsys) -> None:  # noqa: ANN001
    import argparse

    from renderer.cli import add_render_parser, build_request_data

    parser = argparse.ArgumentParser()
    add_render_parser(parser.add_subparsers())
    scene = tmp_path / "request.json"
    scene.write_text(json.dumps({"size": 8, "format": "ktx2", "scene": {}}))

    def fmt(*argv: str) -> str:
        return build_request_data(parser.parse_args(["render", str(scene), *argv]))["format"]

    assert fmt("-o", "out.png") == "png"  # the extension wins over the file...
    assert "the file says ktx2" in capsys.readouterr().err  # ...and says so
    assert fmt("-o", "out.png", "--format", "ktx2") == "ktx2"  # --format wins over both
    assert fmt("-o", "out.ktx2") == "ktx2"
    assert fmt("-o", "out.bin") == "ktx2"  # no known extension: the file decides


def test_huge_quaternion_components_are_normalised_not_lost() -> None:
    box = {"type": "box", "center": [0, 0, 0], "rotation": [1e200, 1e200, 0, 0]}
    (obj,) = validate_request({"scene": {"objects": [box]}}).scene.objects
    assert obj.rotation == pytest.approx((2**-0.5, 2**-0.5, 0.0, 0.0))  # type: ignore[union-attr]
