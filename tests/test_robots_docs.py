"""docs/robots.md lists every geometric assumption of tfs_kin.params (GEOMETRY, SHAPES)."""

from __future__ import annotations

import dataclasses

import pytest

from tfs_kin.params import GEOMETRY, SHAPES


@pytest.mark.parametrize("field", [f.name for f in dataclasses.fields(GEOMETRY) + dataclasses.fields(SHAPES)])
def test_every_assumption_is_documented(repo_root, field):
    text = (repo_root / "docs" / "robots.md").read_text(encoding="utf-8")
    assert f"`{field}`" in text, f"docs/robots.md does not explain the assumption {field}"
