"""Shared test fixtures.

Real recordings are read from ``../shared/data/motion`` beside the clone (never copied into the project).
"""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import settings

# Property tests are deterministic: the same examples on every run (CI reruns are bit-identical).
settings.register_profile("tfs-kin", derandomize=True, print_blob=True)
settings.load_profile("tfs-kin")

REPO_ROOT = Path(__file__).resolve().parents[1]
SHARED_MOTION = REPO_ROOT.parent / "shared" / "data" / "motion"


@pytest.fixture(scope="session")
def shared_motion() -> Path:
    """Folder of the real motion recordings; the test is skipped (with a reason) where it is absent."""
    if not SHARED_MOTION.is_dir():
        pytest.skip(f"real recordings not found at {SHARED_MOTION}")
    return SHARED_MOTION


@pytest.fixture(scope="session")
def repo_root() -> Path:
    return REPO_ROOT
