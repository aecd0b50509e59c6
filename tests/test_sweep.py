"""tfs-kin sweep: config checks, case grid, atomic per-case results and rerun skip, Dask and Ray backends."""

import json

import pytest

from tfs_kin.cli.main import main
from tfs_kin.errors import InputError
from tfs_kin.studies.sweep import case_id, cases, check_config, load_config, run_sweep

TINY = {"activities": ["gait"], "subjects": [60, 66], "controllers": ["station"], "params": ["identified"],
        "fixed": {"duration_s": 0.4, "bound": False}}


def test_config_checks(tmp_path):
    with pytest.raises(InputError):
        check_config({"activities": ["gait"], "colour": ["red"]})
    with pytest.raises(InputError):
        check_config({"activities": ["flying"]})
    with pytest.raises(InputError):
        check_config({"activities": ["gait"], "fixed": {"warp": 9}})
    with pytest.raises(InputError):
        check_config({"controllers": ["pd"]})  # nothing to follow
    p = tmp_path / "c.json"
    p.write_text("{not json")
    with pytest.raises(InputError):
        load_config(p)


def test_example_config_is_valid(repo_root):
    cfg = load_config(repo_root / "examples" / "sweep.json")
    grid = cases(cfg)
    assert len(grid) == 2 * 3 * 3 * 2  # activities x subjects x controllers x variants
    assert len({case_id(c) for c in grid}) == len(grid)  # ids are unique


def test_rerun_skips_finished_cases(tmp_path):
    cfg = check_config(TINY)
    s1 = run_sweep(cfg, tmp_path, backend="sequential", progress=False)
    assert s1["ran"] == 2 and s1["skipped"] == 0
    files = sorted((tmp_path / "cases").glob("*.json"))
    assert len(files) == 2 and not list((tmp_path / "cases").glob("*.tmp"))
    first = files[0].stat().st_mtime_ns
    s2 = run_sweep(cfg, tmp_path, backend="sequential", progress=False)
    assert s2["ran"] == 0 and s2["skipped"] == 2 and files[0].stat().st_mtime_ns == first
    assert [c["joint_error_max_mm"] for c in s1["cases"]] == [c["joint_error_max_mm"] for c in s2["cases"]]
    assert json.loads((tmp_path / "summary.json").read_text())["n_cases"] == 2


def test_dask_local_cluster(tmp_path):
    pytest.importorskip("dask.distributed")
    s = run_sweep(check_config(TINY), tmp_path, backend="dask", progress=False)
    assert s["ran"] == 2 and all("error" not in c for c in s["cases"])


def test_ray_local(tmp_path):
    pytest.importorskip("ray")
    cfg = dict(TINY, subjects=[66])
    s = run_sweep(check_config(cfg), tmp_path, backend="ray", progress=False)
    assert s["ran"] == 1 and all("error" not in c for c in s["cases"])


def test_cli(tmp_path, capsys):
    p = tmp_path / "c.json"
    p.write_text(json.dumps(dict(TINY, subjects=[60])))
    assert main(["sweep", str(p), "--out", str(tmp_path / "out"), "--jobs", "1"]) == 0
    assert "1 cases" in capsys.readouterr().out
    assert main(["sweep", str(tmp_path / "nope.json")]) == 2
