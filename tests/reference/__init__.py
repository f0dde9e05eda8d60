"""A path-traced reference for the lighting (issue 19): Mitsuba 3 renders the scene a
request describes, built here from the request JSON (never from renderer/), with the
service's BRDF as a Python BSDF. See docs/lighting.md, "Reference: Mitsuba 3"."""

from __future__ import annotations

VARIANT = "scalar_rgb"  # llvm_ad_rgb aborts with this machine's LLVM 15


def require_mitsuba() -> None:
    """Import Mitsuba and pick its CPU variant; fail (never skip) naming the set-up step."""
    try:
        import mitsuba as mi
    except ImportError as e:  # pragma: no cover - the message is the point
        raise ImportError(
            "mitsuba is missing: run `make test-deps` (pyproject's test extra)"
        ) from e
    if mi.variant() != VARIANT:
        mi.set_variant(VARIANT)


require_mitsuba()
