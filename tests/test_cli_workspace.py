"""``cablerobot workspace``: files, table, errors (exit code 2, one line, no traceback), Dask scheduler."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cablerobot.cli.main import main

GRID = ["--grid", "-0.4", "0.4", "3", "-0.4", "0.4", "3", "0.5", "1.7", "3"]


def _run(capsys, *argv):
    rc = main(["workspace", *argv, "--no-progress"])
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    return rc, out, err


def test_writes_results_figures_and_summary(tmp_path, capsys):
    out = tmp_path / "ws"
    rc, text, _ = _run(capsys, *GRID, "--eta", "0.2", "0.8", "--orientations", "0,0,0", "0,0,10",
                       "--degrees", "--payload", "1.5", "--verify", "--out", str(out))
    assert rc == 0
    names = ("workspace.npz", "workspace.parquet", "summary.json", "slices_eta0.20.png", "slices_eta0.80.png",
             "orientations_eta0.20.png", "orientations_eta0.80.png")
    for name in names:
        assert (out / name).is_file(), name
    summary = json.loads((out / "summary.json").read_text())
    assert [s["eta"] for s in summary["per_eta"]] == [0.2, 0.8]
    assert summary["grid"]["shape"] == [2, 3, 3, 3]
    assert summary["payload_mass"] == 1.5
    assert summary["oracle_disagreements"] == 0
    assert "| eta" in text and "LP oracle disagreements: 0" in text
    assert "total orientation workspace (feasible at all 2 orientations)" in text
    table_text = text.split("volumes:")[0]  # the feasibility table; the volume table follows
    assert table_text.count("| 0.2 |") == 3  # orientation 1, orientation 2, total
    assert text.split("volumes:")[1].count("| all |") == 3  # one hull for every eta: rows once, eta "all"
    data = np.load(out / "workspace.npz")
    assert data["feasible"].shape == (2, 2, 3, 3, 3)
    np.testing.assert_allclose(data["orientations"][1], [0.0, 0.0, np.radians(10.0)])
    s_low, s_high = summary["per_eta"]
    assert s_high["power_range_W"][1] > s_low["power_range_W"][1]  # more preload costs more power
    import pyarrow.parquet as pq

    table = pq.read_table(out / "workspace.parquet")
    assert table.num_rows == 2 * 2 * 27
    assert {"eta", "orientation", "x", "y", "z", "alpha", "feasible", "margin", "stiffness", "power",
            "f1", "f8"} <= set(table.column_names)
    assert "f0" not in table.column_names  # cables numbered from 1


def test_refuses_non_empty_out_without_force(tmp_path, capsys):
    out = tmp_path / "ws"
    out.mkdir()
    (out / "old.txt").write_text("x")
    rc, _, err = _run(capsys, *GRID, "--out", str(out), "--no-figures")
    assert rc == 2 and "--force" in err
    rc, _, _ = _run(capsys, *GRID, "--out", str(out), "--no-figures", "--force")
    assert rc == 0


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["--grid", "-0.4", "0.4", "3", "0.4", "-0.4", "3", "0.5", "1.7", "3"], "reversed bounds"),
        (["--grid", "-0.4", "0.4", "0", "-0.4", "0.4", "3", "0.5", "1.7", "3"], "empty grid"),
        (["--grid", "-0.4", "nan", "3", "-0.4", "0.4", "3", "0.5", "1.7", "3"], "finite"),
        (["--grid", "-0.4", "0.4", "3"], "expects 9 numbers"),
        ([*GRID, "--orientations", "0,0"], "expected 3"),
        ([*GRID, "--eta", "2"], r"\[0, 1\]"),
        ([*GRID, "--chunk", "0"], "--chunk"),
        ([*GRID, "--max-memory", "0"], "--max-memory"),
        ([*GRID, "--max-memory", "1e-7"], "more than --max-memory .* --force-large"),
        ([*GRID, "--scheduler", "tcp://127.0.0.1:9", "--timeout", "0.5"], "cannot reach the Dask scheduler"),
    ],
)
def test_bad_input_exits_2_with_one_line(tmp_path, capsys, argv, match):
    import re

    rc, _, err = _run(capsys, *argv, "--out", str(tmp_path / "ws"))
    assert rc == 2
    assert err.startswith("cablerobot: error:") and re.search(match, err), err


def test_scheduler_address_gives_the_same_files(tmp_path, capsys):
    distributed = pytest.importorskip("distributed")
    local, remote = tmp_path / "local", tmp_path / "remote"
    assert _run(capsys, *GRID, "--eta", "0.5", "--chunk", "7", "--no-figures", "--out", str(local))[0] == 0
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        rc, text, _ = _run(capsys, *GRID, "--eta", "0.5", "--chunk", "7", "--no-figures",
                           "--out", str(remote), "--scheduler", cluster.scheduler_address)
    assert rc == 0 and cluster.scheduler_address in text
    a, b = np.load(local / "workspace.npz"), np.load(remote / "workspace.npz")
    assert sorted(a.files) == sorted(b.files)
    for k in a.files:
        assert np.array_equal(a[k], b[k], equal_nan=a[k].dtype.kind == "f"), k  # "kind" is a string


def test_planar_robot(tmp_path, capsys):
    rc, text, _ = _run(capsys, "planar4", "--grid", "-0.3", "0.3", "4", "-0.3", "0.3", "4",
                       "--orientations", "0", "0.2", "--out", str(tmp_path / "p"))
    assert rc == 0 and (tmp_path / "p" / "slices_eta0.00.png").is_file()
    assert "m^2" in text


def test_hull_volume_mesh_and_sections(tmp_path, capsys):
    """The mesh written equals the summary's hull volume; the grid volume is points x cell."""
    trimesh = pytest.importorskip("trimesh")
    out = tmp_path / "ws"
    grid = ["--grid", "-0.8", "0.8", "9", "-0.8", "0.8", "9", "0.4", "2.0", "9"]
    rc, text, _ = _run(capsys, "copacabana", *grid, "--eta", "0.5", "--section", "0", "0", "1.2",
                       "--out", str(out), "--no-progress")
    assert rc == 0 and "hull volume m^3" in text
    summary = json.loads((out / "summary.json").read_text())
    total = summary["geometry"]["per_eta"][0]["total_orientation"]
    with np.load(out / "workspace.npz") as z:
        feas = z["total_orientation_feasible"][0]
        cell = np.prod([np.diff(z[a][:2])[0] for a in ("x", "y", "z")])
    assert total["feasible_positions"] == int(feas.sum()) > 0
    assert total["grid_volume"] == pytest.approx(feas.sum() * cell, rel=1e-12)
    mesh = trimesh.load(out / "workspace.stl", force="mesh")
    assert mesh.is_watertight and mesh.volume == pytest.approx(total["mesh_volume"], rel=1e-6)
    assert total["mesh_volume"] == pytest.approx(total["grid_volume"], rel=0.25)
    for plane in ("xy", "xz", "yz"):
        assert (out / f"section_{plane}_eta0.50.png").stat().st_size > 5000
    rc, _, _ = _run(capsys, "copacabana", *grid, "--eta", "0.5", "--no-mesh", "--no-figures",
                    "--out", str(tmp_path / "nomesh"), "--no-progress")
    assert rc == 0 and not list((tmp_path / "nomesh").glob("*.stl"))
    assert "geometry" not in json.loads((tmp_path / "nomesh" / "summary.json").read_text())


@pytest.mark.parametrize(("section", "match"), [(["0", "0"], "expects 3 values"),
                                                (["0", "0", "9"], "z = 9 m lies outside the grid")])
def test_bad_section_fails_before_work(tmp_path, capsys, section, match):
    out = tmp_path / "o"
    rc, _, err = _run(capsys, "copacabana", *GRID, "--section", *section, "--out", str(out))
    assert rc == 2 and match in err and not out.exists()
