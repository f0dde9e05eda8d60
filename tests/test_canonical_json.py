"""canonical_dumps folds -0.0 in the text; it must give exactly what normalising every
float first gives (the obvious, slow definition kept here as the reference)."""

from __future__ import annotations

import json
from typing import Any

from hypothesis import given, settings
from hypothesis import strategies as st

from renderer.cache_key import canonical_dumps


def reference(value: Any) -> str:
    def normalise(v: Any) -> Any:
        if isinstance(v, float):
            return v + 0.0
        if isinstance(v, dict):
            return {k: normalise(x) for k, x in v.items()}
        if isinstance(v, list | tuple):
            return [normalise(x) for x in v]
        return v

    return json.dumps(normalise(value), sort_keys=True, separators=(",", ":"), allow_nan=False)


numbers = st.one_of(
    st.floats(allow_nan=False, allow_infinity=False),
    st.sampled_from([-0.0, 0.0, -0.05, -0.001, -10.0, -1e-07, -0.0e0]),
    st.integers(-(10**6), 10**6),
)
# Strings as requests have them: field names and enum values.
words = st.sampled_from(["size", "seam", "fov", "none", "png", "ktx2", "type", "mesh", "a-0.0"])
values = st.recursive(
    st.one_of(numbers, words, st.booleans(), st.none()),
    lambda inner: st.one_of(
        st.lists(inner, max_size=5),
        st.tuples(inner, inner),
        st.dictionaries(words, inner, max_size=4),
    ),
    max_leaves=40,
)


@settings(max_examples=400, deadline=None)
@given(st.dictionaries(words, values, max_size=5))
def test_folding_negative_zero_in_the_text_matches_the_reference(value: dict) -> None:
    assert canonical_dumps(value) == reference(value)


def test_negative_zero_everywhere_a_number_can_end() -> None:
    value = {"a": [-0.0, -0.0, [-0.0]], "b": -0.0, "c": {"d": -0.0}, "e": -0.001}
    assert canonical_dumps(value) == '{"a":[0.0,0.0,[0.0]],"b":0.0,"c":{"d":0.0},"e":-0.001}'
    assert canonical_dumps(-0.0) == "0.0"
