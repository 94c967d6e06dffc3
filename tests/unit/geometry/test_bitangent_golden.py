"""Regression: the bitangent sets of a few generated maps are exactly what they were.

The digests were recorded before the bitangent finder was optimised (far-field occlusion by
obstacle bounding circles, cheaper grid march); any change of the *set* fails here, even one
that the reference cross-check on small maps would not reach.
"""

from __future__ import annotations

import hashlib

import pytest

from circumnav.world.geometry.bitangents import find_bitangents
from circumnav.world.geometry.layout import build_layout
from circumnav.world.maps.generators import generate

GOLDEN = {
    ("grid", 36): (670, "ca60083cbe462c8dc7f6ea635ae126d2a874dd2b14a29e0dfbb7528497d70742"),
    ("random", 50): (1916, "fff74e57ecc8ebf1ff24387a47bdad4dfaa295a5871d466517413b46166fa93f"),
    # The few-bitangents generator of Fig 8b (corridors between Voronoi cells) since the fidelity
    # work; checked against the reference in test_bitangents.py.
    ("few", 10): (51, "1c9a770673703c4f5d80caa8bfa61e0db9cf3d11477b405368c03acbe9b86d6d"),
    ("room", None): (330, "b4704f171908495bce4cbf1fce2469b6ed2ed3dc3ab20ac94ab36235e4bfc53c"),
}


def digest(kind: str, n: int | None) -> tuple[int, str]:
    m = generate(kind, obstacles=n, seed=0)
    bs = find_bitangents(build_layout(m.obstacles, m.boundary))
    pairs = sorted(zip(bs.u.tolist(), bs.w.tolist(), bs.corner.tolist(), strict=True))
    return len(pairs), hashlib.sha256(repr(pairs).encode()).hexdigest()


@pytest.mark.parametrize(("kind", "n"), list(GOLDEN))
def test_bitangent_set_is_unchanged(kind: str, n: int | None) -> None:
    assert digest(kind, n) == GOLDEN[(kind, n)]


@pytest.mark.parametrize(("kind", "n"), [("grid", 36), ("random", 50), ("room", None)])
def test_bitangent_set_is_unchanged_with_small_blocks(
    kind: str, n: int | None, monkeypatch: pytest.MonkeyPatch
) -> None:
    # Big maps take the code paths that small maps skip: a source's horizon from only its
    # nearest obstacles, several source blocks, several exact batches.
    from circumnav.world.geometry import candidates, segments

    monkeypatch.setattr(candidates, "_NEAR_GROUPS", 5)
    monkeypatch.setattr(candidates, "_GRAZE_GROUPS", 2)
    monkeypatch.setattr(candidates, "_BLOCK_ELEMENTS", 500)
    monkeypatch.setattr(segments, "CHUNK", 97)
    assert digest(kind, n) == GOLDEN[(kind, n)]
