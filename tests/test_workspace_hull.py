"""Workspace geometry: grid and mesh volumes, outlines, STL/PLY export and cross-sections (issue 12, item 2).

References are independent of the code under test: analytic volumes and areas (ellipsoid, ball, disc,
annulus), the exact marching-cubes volume of a box derived by hand (cells with 8, 4, 2 or 1 corners
inside hold h^3, h^3/2, h^3/8, h^3/48), trimesh re-reading the written files, and subset identities
of the total orientation workspace.
"""

from __future__ import annotations

import dataclasses
import json
import sys

import numpy as np
import pytest

import cablerobot as cr
from cablerobot.analysis import WorkspaceGrid, WorkspaceResult, compute_workspace
from cablerobot.analysis.workspace_hull import (
    MESH_EXTRA,
    MissingExtraError,
    grid_volume,
    workspace_intervals,
    workspace_mesh,
    workspace_outline,
)
from cablerobot.studies.workspace_geometry import (
    plot_workspace_section,
    save_workspace_geometry,
    section_indices,
    workspace_geometry,
)

trimesh = pytest.importorskip("trimesh")
pytest.importorskip("skimage")


def _ellipsoid(k: int, abc=(0.5, 0.35, 0.25), centre=(0.0, 0.0, 0.0)):
    axes = [np.linspace(c - 1.2 * s, c + 1.2 * s, k) for s, c in zip(abc, centre, strict=True)]
    X, Y, Z = np.meshgrid(*axes, indexing="ij")
    q = sum(((g - c) / s) ** 2 for g, s, c in zip((X, Y, Z), abc, centre, strict=True))
    return q <= 1.0, axes


def _box_mesh_volume(n: tuple[int, int, int], h: tuple[float, float, float]) -> float:
    """Marching cubes (level 0.5) volume of a full box of (n + 1) points per axis, by cell type."""
    nx, ny, nz = n
    return float(np.prod(h)) * (nx * ny * nz + (nx * ny + ny * nz + nz * nx) + (nx + ny + nz) / 2 + 1 / 6)


# --- volume convergence and exact cases ------------------------------------------------------------------

def test_ellipsoid_volume_converges():
    """Mesh and grid volume of an ellipsoid indicator: within 5 % at 16 points per axis, within 1 % at 64,
    the error shrinking with refinement; one closed surface."""
    exact = 4.0 / 3.0 * np.pi * 0.5 * 0.35 * 0.25
    errors = []
    for k, tol in ((16, 0.05), (64, 0.01)):
        mask, axes = _ellipsoid(k)
        mesh = workspace_mesh(mask, axes)
        assert mesh.watertight and mesh.components == 1
        err = abs(mesh.volume / exact - 1.0)
        assert err < tol, (k, err)
        assert abs(grid_volume(mask, axes) / exact - 1.0) < tol
        errors.append(err)
    assert errors[1] < errors[0] / 4


def test_ball_area_is_a_biased_estimate():
    """The binary indicator's surface area is too large by a few per cent (documented: 5-9 %), not more."""
    r = 0.4
    x = np.linspace(-0.5, 0.5, 40)
    X, Y, Z = np.meshgrid(x, x, x, indexing="ij")
    mesh = workspace_mesh(X**2 + Y**2 + Z**2 <= r * r, [x, x, x])
    rel = mesh.area / (4 * np.pi * r * r) - 1.0
    assert 0.0 < rel < 0.10


@pytest.mark.parametrize("full", [True, False])
def test_box_volume_bounds_and_grid_volume(full):
    """A box of feasible points (the whole grid, or inside a larger grid) gives the box half a step beyond
    its outer points, with the hand-derived volume; the grid volume is points x cell."""
    ax = [np.linspace(-1.0, 1.0, 9), np.linspace(0.0, 0.6, 4), np.linspace(0.5, 2.5, 6)]
    h = tuple(float(a[1] - a[0]) for a in ax)
    mask = np.ones((9, 4, 6), bool)
    if not full:
        mask[:] = False
        mask[2:7, 1:3, 1:5] = True
    sub = [a[np.any(mask, axis=tuple(j for j in range(3) if j != i))] for i, a in enumerate(ax)]
    mesh = workspace_mesh(mask, ax)
    assert mesh.watertight and mesh.components == 1
    lo = np.array([s[0] - d / 2 for s, d in zip(sub, h, strict=True)])
    hi = np.array([s[-1] + d / 2 for s, d in zip(sub, h, strict=True)])
    np.testing.assert_allclose(mesh.bounds, [lo, hi], atol=1e-12)
    n = tuple(s.size - 1 for s in sub)
    assert mesh.volume == pytest.approx(_box_mesh_volume(n, h), rel=1e-9)
    assert grid_volume(mask, ax) == pytest.approx(np.prod([s.size for s in sub]) * np.prod(h), rel=1e-12)
    assert mesh.volume < grid_volume(mask, ax)  # the mesh cuts the box's edges and corners
    tm = mesh.to_trimesh()  # normals point outwards: away from the centre of the (convex) box
    assert np.all(np.einsum("ij,ij->i", tm.face_normals, tm.triangles_center - (lo + hi) / 2) > 0)


def test_components_and_voids():
    """Two separate balls: two components, volume the sum; a hollow ball: the void is a second surface
    and its volume is subtracted."""
    x = np.linspace(-1.0, 1.0, 41)
    X, Y, Z = np.meshgrid(x, x, x, indexing="ij")
    a = (X + 0.5) ** 2 + Y**2 + Z**2 <= 0.3**2
    b = (X - 0.5) ** 2 + Y**2 + Z**2 <= 0.3**2
    two = workspace_mesh(a | b, [x, x, x])
    assert two.components == 2 and two.watertight
    parts = workspace_mesh(a, [x, x, x]).volume + workspace_mesh(b, [x, x, x]).volume
    assert two.volume == pytest.approx(parts, rel=1e-12)
    R2 = X**2 + Y**2 + Z**2
    shell = workspace_mesh((R2 <= 0.8**2) & (R2 > 0.4**2), [x, x, x])
    assert shell.components == 2 and shell.watertight
    assert shell.volume == pytest.approx(4 / 3 * np.pi * (0.8**3 - 0.4**3), rel=0.03)


def test_empty_mask_gives_no_mesh(tmp_path):
    x = np.linspace(0.0, 1.0, 5)
    mesh = workspace_mesh(np.zeros((5, 5, 5), bool), [x, x, x])
    assert mesh.empty and mesh.volume == 0.0 and mesh.area == 0.0 and mesh.components == 0
    assert "empty" in mesh.note and mesh.bounds is None
    with pytest.raises(ValueError, match="nothing to write"):
        mesh.write(tmp_path / "w.stl")
    assert not (tmp_path / "w.stl").exists()
    assert grid_volume(np.zeros((5, 5, 5), bool), [x, x, x]) == 0.0
    outline = workspace_outline(np.zeros((5, 5), bool), [x, x])
    assert outline.area == 0.0 and outline.contours == () and outline.note


# --- files -----------------------------------------------------------------------------------------------

def test_stl_and_ply_round_trip(tmp_path):
    mask, axes = _ellipsoid(24, centre=(0.2, -0.1, 1.5))
    mesh = workspace_mesh(mask, axes)
    for suffix, rel in ((".stl", 1e-5), (".PLY", 1e-6)):  # both store float32 vertices
        path = mesh.write(tmp_path / f"ws{suffix}")
        back = trimesh.load(path, force="mesh")
        assert back.is_watertight
        assert back.volume == pytest.approx(mesh.volume, rel=rel)
        assert back.area == pytest.approx(mesh.area, rel=rel)
        np.testing.assert_allclose(back.bounds, mesh.bounds, atol=1e-5)
    with pytest.raises(ValueError, match=r"\.obj"):
        mesh.write(tmp_path / "ws.obj")


def test_missing_extra_names_it(monkeypatch, tmp_path):
    x = np.linspace(0.0, 1.0, 4)
    mask = np.ones((4, 4, 4), bool)
    mesh = workspace_mesh(mask, [x, x, x])
    monkeypatch.setitem(sys.modules, "skimage", None)
    monkeypatch.setitem(sys.modules, "skimage.measure", None)
    with pytest.raises(MissingExtraError, match=r"scikit-image.*cablerobot\[mesh\]") as info:
        workspace_mesh(mask, [x, x, x])
    assert isinstance(info.value, ImportError) and isinstance(info.value, cr.CableRobotError)
    with pytest.raises(ImportError, match=r"cablerobot\[mesh\]"):
        workspace_outline(mask[..., 0], [x, x])
    monkeypatch.setitem(sys.modules, "trimesh", None)
    with pytest.raises(MissingExtraError, match=r"trimesh.*cablerobot\[mesh\]"):
        mesh.write(tmp_path / "w.stl")
    assert MESH_EXTRA == "cablerobot[mesh]"


# --- plane and line --------------------------------------------------------------------------------------

def test_disc_area_converges_and_annulus_has_a_hole():
    exact = np.pi * 0.8**2
    errors = []
    for k, tol in ((40, 0.02), (160, 0.003)):
        x = np.linspace(-1.0, 1.0, k)
        X, Y = np.meshgrid(x, x, indexing="ij")
        o = workspace_outline(X**2 + Y**2 <= 0.8**2, [x, x])
        assert o.components == 1 and o.holes == 0 and len(o.contours) == 1
        assert all(np.array_equal(c[0], c[-1]) for c in o.contours)  # closed
        errors.append(abs(o.area / exact - 1.0))
        assert errors[-1] < tol
        assert 0.0 < o.perimeter / (2 * np.pi * 0.8) - 1.0 < 0.10  # biased high, documented
    assert errors[1] < errors[0]
    x = np.linspace(-1.0, 1.0, 161)
    X, Y = np.meshgrid(x, x, indexing="ij")
    R2 = X**2 + Y**2
    ring = workspace_outline((R2 <= 0.8**2) & (R2 > 0.3**2), [x, x])
    assert (ring.components, ring.holes) == (1, 1)
    assert ring.area == pytest.approx(np.pi * (0.8**2 - 0.3**2), rel=0.01)


def test_outline_of_a_slice_and_intervals():
    """A spatial grid with one z value is a plane; one with one y and z value a line."""
    x = np.linspace(-1.0, 1.0, 21)
    X, Y = np.meshgrid(x, x, indexing="ij")
    disc = X**2 + Y**2 <= 0.5
    flat = workspace_outline(disc[:, :, None], [x, x, [1.2]])
    plane = workspace_outline(disc, [x, x])
    assert flat.axis_names == ("x", "y") and flat.area == pytest.approx(plane.area, rel=1e-12)
    line = np.array([True, True, False, False, True, True, True, False])
    z = np.linspace(0.0, 0.7, 8)
    iv = workspace_intervals(line[None, None, :], [[0.0], [0.0], z])
    assert iv.axis_name == "z" and iv.components == 2
    np.testing.assert_allclose(iv.intervals, [[-0.05, 0.15], [0.35, 0.65]], atol=1e-12)
    assert iv.length == pytest.approx(grid_volume(line[None, None, :], [[0.0], [0.0], z]), rel=1e-12)


def test_bad_input_is_named():
    x = np.linspace(0.0, 1.0, 4)
    with pytest.raises(ValueError, match="workspace_outline"):
        workspace_mesh(np.ones((4, 4), bool), [x, x])
    with pytest.raises(ValueError, match="axis z"):
        workspace_mesh(np.ones((4, 4, 1), bool), [x, x, [0.0]])
    with pytest.raises(ValueError, match=r"axis y.*equal steps"):
        workspace_mesh(np.ones((4, 4, 4), bool), [x, x**2, x])
    with pytest.raises(ValueError, match="axis x: 3 values"):
        grid_volume(np.ones((4, 4), bool), [x[:3], x])
    with pytest.raises(ValueError, match="boolean"):
        workspace_mesh(np.ones((4, 4, 4)), [x, x, x])
    with pytest.raises(ValueError, match="2 grid axes"):
        workspace_outline(np.ones((4, 4, 4), bool), [x, x, x])


# --- workspace results: real robots ----------------------------------------------------------------------

_ORIENTATIONS = [[0.0, 0.0, 0.0], [0.0, 0.0, np.radians(10.0)]]
_BOUNDS = [(-1.6, 2.3, 0), (-1.1, 1.1, 0), (-0.3, 2.6, 0)]


def _copacabana(count: int) -> WorkspaceResult:
    robot = cr.load_robot("copacabana")
    grid = WorkspaceGrid.from_bounds(robot, [(lo, hi, count) for lo, hi, _ in _BOUNDS], _ORIENTATIONS)
    return compute_workspace(robot, grid, [0.5], keep_forces=False)


@pytest.fixture(scope="module")
def copacabana_results() -> tuple[WorkspaceResult, WorkspaceResult]:
    return _copacabana(16), _copacabana(32)


def test_copacabana_volume_converges(copacabana_results):
    """Total orientation workspace of copacabana (2 orientations, eta 0.5) on 16^3 and 32^3 grids: the mesh
    volumes agree within 5 %, and on the finer grid mesh and grid volume agree within 3 %."""
    coarse, fine = (workspace_geometry(r) for r in copacabana_results)
    json.dumps(fine, allow_nan=False)
    c, f = (g["per_eta"][0]["total_orientation"] for g in (coarse, fine))
    assert f["mesh_volume"] > 1.0 and c["mesh_volume"] > 1.0
    assert c["mesh_volume"] == pytest.approx(f["mesh_volume"], rel=0.05)
    assert f["mesh_volume"] == pytest.approx(f["grid_volume"], rel=0.03)
    assert f["watertight"] and f["components"] >= 1 and f["surface_area"] > 0
    assert fine["dimension"] == 3 and fine["volume_unit"] == "m^3" and fine["surface_unit"] == "m^2"
    per = fine["per_eta"][0]["per_orientation"]
    assert [p["orientation_index"] for p in per] == [1, 2]
    for p in per:  # the total orientation workspace is a subset of each orientation's
        assert p["grid_volume"] >= f["grid_volume"]
        assert p["feasible_positions"] >= f["feasible_positions"]
    result = copacabana_results[1]
    cell = float(np.prod(result.grid.spacing))
    assert f["grid_volume"] == pytest.approx(result.total_orientation_feasible[0].sum() * cell, rel=1e-12)


def _nonblank(path) -> None:
    from matplotlib.image import imread

    img = imread(path)[..., :3]
    assert img.shape[0] > 200 and img.shape[1] > 200
    assert np.mean(np.any(img < 0.9, axis=-1)) > 0.05  # a good part of the picture is not white
    assert img.std() > 0.05


def test_save_geometry_writes_meshes_and_sections(copacabana_results, tmp_path):
    result = copacabana_results[0]
    files = save_workspace_geometry(result, tmp_path, robot=cr.load_robot("copacabana"))
    names = sorted(p.name for p in files)
    assert names == ["section_xy_eta0.50.png", "section_xz_eta0.50.png", "section_yz_eta0.50.png",
                     "workspace.ply", "workspace.stl"]
    geo = workspace_geometry(result)["per_eta"][0]["total_orientation"]
    for suffix in ("stl", "ply"):
        back = trimesh.load(tmp_path / f"workspace.{suffix}", force="mesh")
        assert back.volume == pytest.approx(geo["mesh_volume"], rel=1e-5)
    for name in names[:3]:
        _nonblank(tmp_path / name)
    with pytest.raises(ValueError, match="section z = 9 m lies outside"):
        save_workspace_geometry(result, tmp_path / "bad", at=(0.0, 0.0, 9.0))
    assert not (tmp_path / "bad").exists() or not any((tmp_path / "bad").iterdir())


def test_section_through_the_feasible_centre_or_a_given_point():
    """A synthetic result: a ball of feasible points centred off the grid centre, margin = depth inside."""
    robot = cr.load_robot("copacabana")
    grid = WorkspaceGrid.from_bounds(robot, [(-1.0, 1.0, 21), (-1.0, 1.0, 21), (0.0, 2.0, 21)])
    X, Y, Z = np.meshgrid(*grid.axes, indexing="ij")
    depth = 0.5 - np.sqrt((X - 0.3) ** 2 + (Y + 0.2) ** 2 + (Z - 1.2) ** 2)
    feas = (depth >= 0)[None, None]
    margin = np.where(feas, depth[None, None], -1.0).astype(np.float32)
    nan = np.full(feas.shape, np.nan, np.float32)
    result = WorkspaceResult(grid=grid, etas=np.array([0.5]), payload_mass=0.0, payload_cog=np.zeros(3),
                             f_min=robot.f_min, f_max=robot.f_max, valid=np.ones(grid.shape, bool),
                             feasible=feas, margin=margin, stiffness=nan, power=nan, forces=None)
    assert section_indices(result) == (13, 8, 12)  # nearest grid point to (0.3, -0.2, 1.2)
    assert section_indices(result, at=(None, None, 0.42)) == (13, 8, 4)
    fig = plot_workspace_section(result, 0, "xz", at=(0.0, 0.52, None), robot="myrobot")
    title = fig._suptitle.get_text()
    assert "myrobot" in title and "xz section at y = 0.5 m" in title and "eta = 0.5" in title
    assert [a.get_xlabel() for a in fig.axes[:1]] == ["x (m)"] and fig.axes[0].get_ylabel() == "z (m)"
    with pytest.raises(ValueError, match="3 values"):
        section_indices(result, at=(0.0, 0.0))
    geo = workspace_geometry(result)["per_eta"][0]["total_orientation"]
    assert geo["mesh_volume"] == pytest.approx(4 / 3 * np.pi * 0.5**3, rel=0.08)  # 5 steps per radius
    assert "per_orientation" not in workspace_geometry(result)["per_eta"][0]
    if {"kind", "closure_measure"} <= {f.name for f in dataclasses.fields(WorkspaceResult)}:
        closure = dataclasses.replace(result, kind="closure", closure_measure=np.where(feas[0], 0.25, 0.0))
        fig = plot_workspace_section(closure, 0, "xy")
        assert "wrench-closure workspace" in fig._suptitle.get_text()
        assert fig.axes[1].get_ylabel() == "closure measure (-)"  # the colour bar
        assert workspace_geometry(closure)["kind"] == "closure"


def test_planar_robot_outline_and_xy_section_only(tmp_path):
    robot = cr.load_robot("planar4")
    grid = WorkspaceGrid.from_bounds(robot, [(-0.95, 0.95, 39), (-0.95, 0.95, 39)])
    result = compute_workspace(robot, grid, [0.0, 1.0], keep_forces=False, scheduler="sync")
    geo = workspace_geometry(result)
    json.dumps(geo, allow_nan=False)
    assert geo["dimension"] == 2 and geo["volume_unit"] == "m^2" and geo["surface_unit"] == "m"
    tot = geo["per_eta"][0]["total_orientation"]
    assert tot["grid_volume"] > 0 and tot["mesh_volume"] == pytest.approx(tot["grid_volume"], rel=0.05)
    assert tot["components"] >= 1 and tot["watertight"] is None
    files = save_workspace_geometry(result, tmp_path, robot=robot)
    assert sorted(p.name for p in files) == ["section_xy_eta0.00.png", "section_xy_eta1.00.png"]
    _nonblank(files[0])
    with pytest.raises(ValueError, match="no xz section"):
        plot_workspace_section(result, 0, "xz")


def test_empty_workspace_result_warns_and_writes_sections(tmp_path):
    robot = cr.load_robot("copacabana")
    grid = WorkspaceGrid.from_bounds(robot, [(-0.5, 0.5, 5), (-0.5, 0.5, 5), (1.0, 2.0, 5)])
    result = compute_workspace(robot, grid, [0.5], payload_mass=1e5, keep_forces=False, scheduler="sync")
    assert not result.feasible.any()
    geo = workspace_geometry(result)["per_eta"][0]["total_orientation"]
    json.dumps(geo, allow_nan=False)
    assert geo["grid_volume"] == 0.0 and geo["mesh_volume"] == 0.0 and geo["note"]
    assert geo["relative_difference"] is None
    with pytest.warns(UserWarning, match="no mesh written"):
        files = save_workspace_geometry(result, tmp_path)
    assert sorted(p.suffix for p in files) == [".png"] * 3


def test_one_mesh_and_one_table_row_when_every_eta_gives_the_same_workspace(tmp_path):
    """Feasibility does not depend on eta: one hull for all etas; different masks get one file per eta."""
    from cablerobot.studies.workspace_geometry import format_geometry_table, same_for_every_eta

    robot = cr.load_robot("copacabana")
    grid = WorkspaceGrid.from_bounds(robot, [(-0.8, 0.8, 8), (-0.8, 0.8, 8), (0.4, 2.0, 8)])
    res = compute_workspace(robot, grid, [0.2, 0.8], scheduler="sync")
    assert same_for_every_eta(res)
    geo = workspace_geometry(res)
    assert geo["same_for_every_eta"] and geo["per_eta"][0]["total_orientation"] == \
        geo["per_eta"][1]["total_orientation"]
    table = format_geometry_table(geo)
    assert len(table.splitlines()) == 3 and "| all |" in table
    files = save_workspace_geometry(res, tmp_path / "same", figures=False)
    assert sorted(p.name for p in files) == ["workspace.ply", "workspace.stl"]
    feas = np.array(res.feasible)
    feas[1].reshape(-1)[np.flatnonzero(feas[1])[0]] = False  # one point less at eta 0.8
    other = dataclasses.replace(res, feasible=feas)
    assert not same_for_every_eta(other) and not workspace_geometry(other)["same_for_every_eta"]
    files = save_workspace_geometry(other, tmp_path / "differ", figures=False)
    assert sorted(p.name for p in files) == ["workspace_eta0.20.ply", "workspace_eta0.20.stl",
                                             "workspace_eta0.80.ply", "workspace_eta0.80.stl"]
