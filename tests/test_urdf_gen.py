"""The checked-in URDFs are the generator's output, and urdfdom accepts every one of them."""

from __future__ import annotations

import shutil
import subprocess
import xml.etree.ElementTree as ET

import pytest

from tfs_kin.errors import ModelError
from tfs_kin.robots import URDF_NAMES, urdf_text, write_all
from tfs_kin.robots.urdf_gen import Shape, composite_inertia


@pytest.mark.parametrize("name", URDF_NAMES)
def test_checked_in_urdf_is_up_to_date(repo_root, name):
    path = repo_root / "urdf" / f"{name}.urdf"
    assert path.is_file(), f"{path} missing: run python -m tfs_kin.robots urdf/"
    assert path.read_text(encoding="utf-8") == urdf_text(name), (
        f"{path} is out of date with tfs_kin/params.py: run python -m tfs_kin.robots urdf/"
    )


def test_generator_is_deterministic_and_writes_every_file(tmp_path):
    paths = write_all(tmp_path)
    assert sorted(p.name for p in paths) == sorted(f"{n}.urdf" for n in URDF_NAMES)
    first = {p.name: p.read_bytes() for p in paths}
    write_all(tmp_path)
    assert {p.name: p.read_bytes() for p in paths} == first
    assert not list(tmp_path.glob(".*tmp"))


@pytest.mark.skipif(shutil.which("check_urdf") is None, reason="check_urdf (liburdfdom-tools) not installed")
@pytest.mark.parametrize("name", URDF_NAMES)
def test_check_urdf_accepts(repo_root, name):
    path = repo_root / "urdf" / f"{name}.urdf"
    res = subprocess.run(["check_urdf", str(path)], capture_output=True, text=True, timeout=30)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "Successfully Parsed XML" in res.stdout


@pytest.mark.parametrize("name", URDF_NAMES)
def test_only_primitive_shapes_and_si(name):
    root = ET.fromstring(urdf_text(name))
    assert root.find(".//mesh") is None
    kinds = {g.tag for geo in root.iter("geometry") for g in geo}
    assert kinds <= {"box", "cylinder"}
    for inertia in root.iter("inertia"):
        ixx, iyy, izz = (float(inertia.get(k)) for k in ("ixx", "iyy", "izz"))
        # a physical inertia tensor: positive principal moments obeying the triangle inequality
        assert ixx > 0 and iyy > 0 and izz > 0
        assert ixx + iyy >= izz and iyy + izz >= ixx and ixx + izz >= iyy


def test_unknown_name_is_a_model_error():
    with pytest.raises(ModelError):
        urdf_text("tfs_3miwd")


def test_composite_inertia_matches_a_single_box_split_in_two():
    # one 2 x 1 x 1 box of 6 kg equals two unit cubes of 3 kg side by side
    whole_com, whole = composite_inertia(6.0, [Shape("box", (2.0, 1.0, 1.0), (0.0, 0.0, 0.0), "body")])
    halves = [
        Shape("box", (1.0, 1.0, 1.0), (-0.5, 0.0, 0.0), "body"),
        Shape("box", (1.0, 1.0, 1.0), (0.5, 0.0, 0.0), "body"),
    ]
    com, split = composite_inertia(6.0, halves)
    assert com == pytest.approx(whole_com, abs=1e-15)
    assert split == pytest.approx(whole, rel=1e-12, abs=1e-15)
    assert whole[:3] == pytest.approx((1.0, 2.5, 2.5))
    with pytest.raises(ModelError):
        composite_inertia(0.0, halves)
