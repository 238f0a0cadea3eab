"""Robot and mesh input bounded in memory and strict (issue 20).

- the duplicate-anchor check is O(m log m): 10^5 cables load in seconds with bounded memory, and the
  check flags exactly what the former ``m x m`` check flagged (a small reference copy below);
- input files have size limits (``CABLEROBOT_MAX_INPUT_MB``, ``CABLEROBOT_MAX_MESH_MB``), checked
  before reading;
- names: length limit, no control or bidi characters (also through the CLI and the importers);
- JSON keys given twice are refused (TOML refuses them itself);
- a NaN triangle in a mesh file is refused, naming the triangle.
"""

from __future__ import annotations

import json
import time
import tracemalloc
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cablerobot.errors import ModelError
from cablerobot.model.io import read_robot_file
from cablerobot.model.limits import (
    MAX_NAME_LENGTH,
    MESH_LIMIT_ENV,
    ROBOT_LIMIT_ENV,
    check_file_size,
    text_problem,
)
from cablerobot.model.obstacles import read_mesh_file
from cablerobot.model.schema import DUPLICATE_TOL, duplicate_anchor_pair, robot_from_dict

ESC = "\x1b"
_BOX = {"lo": [0, 0, 0], "hi": [1, 1, 1]}
BIDI = "\u202e"


def _robot_dict(m: int, seed: int = 0) -> dict:
    rng = np.random.default_rng(seed)
    fa = rng.uniform(-5.0, 5.0, (m, 3))
    pa = rng.uniform(-0.3, 0.3, (m, 3))
    return {
        "name": "many",
        "motion_pattern": "3R3T",
        "platform": {"mass": 10.0, "inertia": [[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]]},
        "cables": [
            {"frame_anchor": a.tolist(), "platform_anchor": b.tolist()} for a, b in zip(fa, pa, strict=True)
        ],
    }


def _small_dict(**changes: object) -> dict:
    d = _robot_dict(8, seed=3)
    d.update(changes)
    return d


def _load(d: dict, source: str = "<dict>"):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return robot_from_dict(d, source)


def _one_line(msg: str, limit: int | None = None) -> None:
    assert "\n" not in msg
    if limit is not None:
        assert len(msg) < limit, msg


# --------------------------------------------------------------------------- duplicate anchors


def _reference_pair(
    frame: np.ndarray, plat: np.ndarray, tol: float = DUPLICATE_TOL
) -> tuple[int, int] | None:
    """The former O(m^2) check of ``model/schema.py``, verbatim."""
    d_frame = np.linalg.norm(frame[:, None, :] - frame[None, :, :], axis=-1)
    d_plat = np.linalg.norm(plat[:, None, :] - plat[None, :, :], axis=-1)
    same = (d_frame <= tol) & (d_plat <= tol)
    np.fill_diagonal(same, False)
    if not np.any(same):
        return None
    i, j = sorted(int(k) for k in np.argwhere(same)[0])
    return i, j


# steps around the tolerance: exact duplicates, clear near-duplicates, the boundary, and just outside
_STEPS = [0.0, 0.0, 0.3e-9, 0.7e-9, 1e-9, 1.0000001e-9, 1.2e-9, 2e-9, 1e-3]


@st.composite
def _anchor_sets(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray]:
    m = draw(st.integers(2, 40))
    n_base = draw(st.integers(1, 6))
    base_f = np.array(draw(st.lists(st.tuples(*[st.integers(-3, 3)] * 3), min_size=n_base, max_size=n_base)),
                      dtype=float) * 0.5
    base_p = np.array(draw(st.lists(st.tuples(*[st.integers(-2, 2)] * 3), min_size=n_base, max_size=n_base)),
                      dtype=float) * 0.1
    which = draw(st.lists(st.integers(0, n_base - 1), min_size=m, max_size=m))
    frame, plat = base_f[which].copy(), base_p[which].copy()
    for arr in (frame, plat):
        for i in range(m):
            axis = draw(st.integers(0, 2))
            arr[i, axis] += draw(st.sampled_from(_STEPS)) * draw(st.sampled_from([-1.0, 1.0]))
    return frame, plat


@settings(max_examples=300, deadline=None)
@given(_anchor_sets())
def test_duplicate_check_flags_what_the_m_by_m_check_flagged(sets: tuple[np.ndarray, np.ndarray]) -> None:
    frame, plat = sets
    assert duplicate_anchor_pair(frame, plat) == _reference_pair(frame, plat)


def test_duplicate_check_on_random_near_duplicates() -> None:
    rng = np.random.default_rng(7)
    for _ in range(200):
        m = int(rng.integers(2, 60))
        frame = rng.integers(-2, 3, (m, 3)).astype(float) + rng.choice([0.0, 5e-10, 1e-9, 1.5e-9], (m, 3))
        plat = rng.integers(-1, 2, (m, 3)).astype(float) * 0.1 + rng.choice([0.0, 7e-10, 1e-9], (m, 3))
        assert duplicate_anchor_pair(frame, plat) == _reference_pair(frame, plat)


def test_duplicate_check_dense_clusters() -> None:
    """Many identical or nearly identical cables (more than the k-d tree's k nearest)."""
    base = np.zeros((50, 3))
    near = base + np.arange(50)[:, None] * 1e-12  # 50 distinct points, all within tol of each other
    plat = np.zeros((50, 3))
    for frame in (base, near):
        assert duplicate_anchor_pair(frame, plat) == _reference_pair(frame, plat) == (0, 1)
    # a shared platform point (legal) with frame anchors just over tol apart along a line: no duplicate
    line = np.arange(50)[:, None] * np.array([[1.01e-9, 0.0, 0.0]])
    assert duplicate_anchor_pair(line, np.zeros((50, 3))) is None
    assert _reference_pair(line, np.zeros((50, 3))) is None


@pytest.fixture(scope="module")
def big() -> dict:
    """A 10^5-cable robot (3R3T, random anchors); tests that change it put it back."""
    return _robot_dict(100_000)


def _peak_growth(fn) -> tuple[object, float, str]:  # type: ignore[no-untyped-def]
    """``fn()``, and the growth of the process's peak memory while it ran (bytes), and how measured.

    Linux: VmHWM after resetting it (``/proc/self/clear_refs``), over VmRSS before; elsewhere
    tracemalloc (slower, Python allocations only).
    """
    def status(key: str) -> float:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith(key + ":"):
                return float(line.split()[1]) * 1024
        raise KeyError(key)

    try:
        Path("/proc/self/clear_refs").write_text("5")
        before = status("VmRSS")
    except OSError:
        tracemalloc.start()
        try:
            out = fn()
            return out, float(tracemalloc.get_traced_memory()[1]), "tracemalloc"
        finally:
            tracemalloc.stop()
    out = fn()
    return out, status("VmHWM") - before, "VmHWM"


def test_100k_cables_load_fast_and_bounded(big: dict) -> None:
    t0 = time.perf_counter()
    robot, growth, how = _peak_growth(lambda: _load(big))
    elapsed = time.perf_counter() - t0
    assert robot.m == 100_000
    # the former check needed 224 GiB (m x m x 3 float64) and raised MemoryError
    assert growth < 500e6, f"peak memory growth {growth / 1e6:.0f} MB ({how})"
    assert elapsed < 30.0, f"{elapsed:.1f} s"


def test_100k_cables_design_checks_bounded(big: dict) -> None:
    from cablerobot.analysis.design_checks import check_design, rank_deficiency

    robot = _load(big)
    t0 = time.perf_counter()
    _, growth, how = _peak_growth(lambda: check_design(robot))
    # A^T of all 180 sampled poses at once took 3.3 GB and 9 s; a pose of full rank now ends the check
    assert growth < 300e6, f"peak memory growth {growth / 1e6:.0f} MB ({how})"
    assert time.perf_counter() - t0 < 30.0
    msg, rank, count = rank_deficiency(robot)
    assert msg is None and rank == 6 and 1 <= count < 180


def test_100k_cables_duplicate_found_and_named(big: dict) -> None:
    cables = big["cables"]
    saved = cables[76_543]
    cables[76_543] = dict(cables[12_345])
    cables[76_543]["frame_anchor"] = [x + 3e-10 for x in cables[12_345]["frame_anchor"]]
    try:
        t0 = time.perf_counter()
        with pytest.raises(ModelError) as exc:
            _load(big, "big.toml")
        assert time.perf_counter() - t0 < 30.0
    finally:
        cables[76_543] = saved
    msg = str(exc.value)
    _one_line(msg)
    assert msg.startswith("big.toml: cables[76543].frame_anchor: duplicate cable:")
    assert "equal those of cables[12345]" in msg


def test_duplicate_names_among_many_cables_named_fast(big: dict) -> None:
    """The former ``names.count`` per cable took ~m^2 steps when the repeat comes late."""
    cables = big["cables"]
    for i, c in enumerate(cables):
        c["name"] = f"c{i}"
    cables[-1]["name"] = cables[-2]["name"]
    try:
        t0 = time.perf_counter()
        with pytest.raises(ModelError, match=r"cable names must be unique, 'c99998' appears twice"):
            _load(big)
        assert time.perf_counter() - t0 < 15.0
    finally:
        for c in cables:
            del c["name"]


def test_duplicate_message_unchanged() -> None:
    d = _small_dict()
    d["cables"][5] = dict(d["cables"][2])
    with pytest.raises(ModelError) as exc:
        _load(d, "r.toml")
    fa, pa = d["cables"][2]["frame_anchor"], d["cables"][2]["platform_anchor"]
    assert str(exc.value) == (
        f"r.toml: cables[5].frame_anchor: duplicate cable: frame anchor {fa} and platform anchor {pa} equal "
        "those of cables[2] (two cables need different frame or platform anchors)"
    )


# --------------------------------------------------------------------------- file sizes


def _sparse(path: Path, size: int) -> Path:
    with open(path, "wb") as f:
        f.truncate(size)  # sparse: no 200 MB written
    return path


@pytest.mark.parametrize("suffix", [".toml", ".json", ".wcrfx"])
def test_robot_file_over_limit_refused_before_reading(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                      suffix: str) -> None:
    monkeypatch.delenv(ROBOT_LIMIT_ENV, raising=False)
    path = _sparse(tmp_path / f"huge{suffix}", 200_000_000)

    def no_read(self: Path) -> bytes:  # pragma: no cover - the point is that it is not called
        raise AssertionError("read before the size check")

    with monkeypatch.context() as mp:
        mp.setattr(Path, "read_bytes", no_read)
        with pytest.raises(ModelError) as exc:
            read_robot_file(path)
    msg = str(exc.value)
    _one_line(msg, 300)
    assert str(path) in msg and "200.0 MB" in msg and "64 MB" in msg and ROBOT_LIMIT_ENV in msg
    # a lower limit refuses a smaller file, a higher one lets it through, to the parser (which
    # refuses NUL bytes)
    small = _sparse(tmp_path / f"small{suffix}", 2_000_000)
    monkeypatch.setenv(ROBOT_LIMIT_ENV, "1.5")
    with pytest.raises(ModelError, match=r"file of 2\.0 MB is over the 1\.5 MB limit"):
        read_robot_file(small)
    monkeypatch.setenv(ROBOT_LIMIT_ENV, "3")
    with pytest.raises(ModelError) as exc:
        read_robot_file(small)
    assert ROBOT_LIMIT_ENV not in str(exc.value) and "MB limit" not in str(exc.value)


def test_device_refused(tmp_path: Path) -> None:
    link = tmp_path / "zero.toml"
    try:
        link.symlink_to("/dev/zero")
    except OSError:  # pragma: no cover
        pytest.skip("no symlinks or /dev/zero")
    if not Path("/dev/zero").exists():  # pragma: no cover
        pytest.skip("no /dev/zero")
    with pytest.raises(ModelError, match=r"zero\.toml: not a regular file"):
        read_robot_file(link)
    with pytest.raises(ModelError, match=r"not a regular file"):
        read_mesh_file(Path("/dev/zero"))


def test_bad_limit_variable_refused(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = tmp_path / "r.toml"
    path.write_text("x = 1\n")
    for bad in ("abc", "-1", "0", "nan"):
        monkeypatch.setenv(ROBOT_LIMIT_ENV, bad)
        with pytest.raises(ModelError, match=rf"{ROBOT_LIMIT_ENV} = .*expected a positive number"):
            read_robot_file(path)


def test_caspr_file_over_limit(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(ROBOT_LIMIT_ENV, "1")
    _sparse(tmp_path / "m_bodies.xml", 2_000_000)
    (tmp_path / "m_cables.xml").write_text("<cables/>")
    with pytest.raises(ModelError, match=r"m_bodies\.xml: file of 2\.0 MB is over the 1 MB limit"):
        read_robot_file(tmp_path / "m_cables.xml")


def test_mesh_over_limit_refused_then_overridden(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(MESH_LIMIT_ENV, raising=False)
    path = _sparse(tmp_path / "huge.stl", 500_000_000)
    with pytest.raises(ModelError) as exc:
        read_mesh_file(path, where="r.toml: obstacles[0].mesh")
    msg = str(exc.value)
    _one_line(msg, 300)
    assert msg.startswith("r.toml: obstacles[0].mesh: ")
    assert "huge.stl" in msg and "500.0 MB" in msg and "50 MB" in msg and MESH_LIMIT_ENV in msg
    check_file_size(tmp_path / "missing.stl", "mesh")  # a missing file is left to the reader
    monkeypatch.setenv(MESH_LIMIT_ENV, "1")
    small = _sparse(tmp_path / "small.stl", 1_500_000)
    with pytest.raises(ModelError, match="over the 1 MB limit"):
        read_mesh_file(small)
    monkeypatch.setenv(MESH_LIMIT_ENV, "2")
    with pytest.raises(ModelError) as exc:  # through to trimesh: a file of zeros is no mesh
        read_mesh_file(small)
    assert "MB limit" not in str(exc.value)


# --------------------------------------------------------------------------- names


@pytest.mark.parametrize("field", ["robot", "cable", "obstacle"])
def test_long_name_refused_short_message(field: str) -> None:
    name = "N" * 5_000_000
    d = _small_dict()
    if field == "robot":
        d["name"], where = name, "name"
    elif field == "cable":
        d["cables"][3]["name"], where = name, "cables[3].name"
    else:
        d["obstacles"], where = [{"name": name, "box": _BOX}], "obstacles[0].name"
    with pytest.raises(ModelError) as exc:
        _load(d, "r.toml")
    msg = str(exc.value)
    _one_line(msg, 200)
    assert msg.startswith(f"r.toml: {where}: 5000000 characters, over the limit of {MAX_NAME_LENGTH}")
    assert "N" * 40 in msg and "N" * 41 not in msg


def test_name_at_limit_accepted() -> None:
    robot = _load(_small_dict(name="n" * MAX_NAME_LENGTH))
    assert len(robot.name) == MAX_NAME_LENGTH


def test_long_string_in_other_field_not_printed_whole() -> None:
    with pytest.raises(ModelError) as exc:
        _load(_small_dict(motion_pattern="X" * 1_000_000))
    msg = str(exc.value)
    _one_line(msg, 400)
    assert "motion_pattern" in msg and "1000000 characters" in msg


@pytest.mark.parametrize("bad", [ESC + "[31mred", "\x07", "\x7f", "\x9b31m", BIDI, "\u2066", "a\nb", "\x00"])
@pytest.mark.parametrize("field", ["robot", "cable", "obstacle"])
def test_control_characters_in_names_refused(bad: str, field: str) -> None:
    d = _small_dict()
    name = f"x{bad}y"
    if field == "robot":
        d["name"], where = name, "name"
    elif field == "cable":
        d["cables"][1]["name"], where = name, "cables[1].name"
    else:
        d["obstacles"], where = [{"name": name, "box": _BOX}], "obstacles[0].name"
    with pytest.raises(ModelError) as exc:
        _load(d, "r.toml")
    msg = str(exc.value)
    _one_line(msg, 300)
    assert msg.startswith(f"r.toml: {where}: contains the ")
    assert msg.isprintable() and msg.isascii()  # escaped, e.g. '\x1b', '\u202e'
    assert repr(bad[0])[1:-1] in msg


def test_description_may_span_lines_but_not_hold_escapes() -> None:
    assert _load(_small_dict(description="line one\n\tline two")).description.startswith("line one")
    with pytest.raises(ModelError, match=r"description: contains the control character '\\x1b'"):
        _load(_small_dict(description=f"{ESC}]0;title\x07"))
    assert text_problem("Seil \u00f6 \u00e9") is None  # printable non-ASCII is fine


def test_cli_info_refuses_escape_in_name(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from cablerobot.cli.main import main

    d = _small_dict(name=f"evil{ESC}]0;pwned{ESC}\\{ESC}[2J")
    d["cables"][0]["name"] = f"c{BIDI}1"
    path = tmp_path / "evil.json"
    path.write_text(json.dumps(d))
    assert main(["info", str(path)]) == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert ESC not in err and BIDI not in err
    assert "name: contains the control character '\\x1b'" in lines[0]

    d = _small_dict()
    d["cables"][4]["name"] = f"c{BIDI}4"
    path.write_text(json.dumps(d))
    assert main(["info", str(path)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and BIDI not in err
    assert "cables[4].name: contains the bidi control character '\\u202e' (U+202E)" in err


def test_wirex_chain_id_with_escape_refused(tmp_path: Path) -> None:
    # XML 1.0 has no ESC, but it allows C1 controls (U+009B is CSI, an escape introducer), newlines
    # and bidi overrides
    xml = (
        '<models><robot name="tri" motionpattern="3T"><geometry>'
        '<chain id="1"><base x="0" y="2" z="2"/><platform x="0" y="0" z="0"/></chain>'
        '<chain id="2@BAD@"><base x="-2" y="-1" z="2"/><platform x="0" y="0" z="0"/></chain>'
        '<chain id="3"><base x="2" y="-1" z="2"/><platform x="0" y="0" z="0"/></chain>'
        '<chain id="4"><base x="0" y="0" z="0"/><platform x="0" y="0" z="0"/></chain>'
        '</geometry><platform mass="1.5"/></robot></models>'
    )
    path = tmp_path / "evil.wcrfx"
    for bad, shown in (("&#155;31m", "control character '\\x9b' (U+009B)"),
                       (BIDI, "bidi control character '\\u202e' (U+202E)"),
                       ("&#10;", "control character '\\n' (U+000A)")):
        path.write_text(xml.replace("@BAD@", bad), "utf-8")
        with pytest.raises(ModelError) as exc:
            read_robot_file(path)
        msg = str(exc.value)
        _one_line(msg, 300)
        assert msg.isprintable() and msg.isascii()
        assert f"geometry/chain[2]@id: contains the {shown}" in msg
    path.write_text(xml.replace('name="tri"', f'name="t{BIDI}"').replace("@BAD@", ""), "utf-8")
    with pytest.raises(ModelError, match=r"robot@name: contains the bidi control character"):
        read_robot_file(path)


def test_caspr_cable_name_with_bidi_refused(tmp_path: Path) -> None:
    src = Path(__file__).parent / "data" / "community" / "caspr"
    cables = sorted(src.rglob("*_cables.xml"))
    if not cables:  # pragma: no cover
        pytest.skip("no CASPR model in tests/data")
    c = cables[0]
    bodies = c.with_name(c.name[: -len("_cables.xml")] + "_bodies.xml")
    text = c.read_text("utf-8")
    if 'name="' not in text:  # pragma: no cover
        pytest.skip("CASPR model without cable names")
    out = tmp_path / c.name
    out.write_text(text.replace('name="', f'name="{BIDI}', 1), "utf-8")
    (tmp_path / bodies.name).write_text(bodies.read_text("utf-8"), "utf-8")
    with pytest.raises(ModelError) as exc:
        read_robot_file(out)
    msg = str(exc.value)
    _one_line(msg, 400)
    assert BIDI not in msg and "@name: contains the bidi control character '\\u202e'" in msg


# --------------------------------------------------------------------------- duplicate keys


def test_json_duplicate_key_refused(tmp_path: Path) -> None:
    d = _small_dict()
    text = json.dumps(d, indent=1)
    text = text.replace('"mass": 10.0', '"mass": 10.0,\n  "mass": 1000.0', 1)
    path = tmp_path / "dup.json"
    path.write_text(text)
    with pytest.raises(ModelError) as exc:
        read_robot_file(path)
    msg = str(exc.value)
    _one_line(msg, 300)
    line = text[: text.index('"platform": {')].count("\n") + 1
    assert msg.startswith(f"{path}: duplicate JSON key 'mass' in the object at line {line}, column ")
    # top level, and nested in a list
    path.write_text('{"name": "a", "name": "b"}')
    with pytest.raises(ModelError, match=r"duplicate JSON key 'name' in the object at line 1, column 1"):
        read_robot_file(path)
    d = _small_dict()
    text = json.dumps(d).replace('"frame_anchor"', '"EA": 1, "EA": 2, "frame_anchor"', 1)
    path.write_text(text)
    with pytest.raises(ModelError, match=r"duplicate JSON key 'EA'"):
        read_robot_file(path)
    # without duplicates the same file loads
    path.write_text(json.dumps(_small_dict()))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert read_robot_file(path).m == 8


def test_toml_duplicate_key_refused(tmp_path: Path) -> None:
    path = tmp_path / "dup.toml"
    path.write_text('name = "a"\nname = "b"\nmotion_pattern = "3T"\n')
    with pytest.raises(ModelError, match=r"dup\.toml: not valid TOML: Cannot overwrite a value \(at line 2"):
        read_robot_file(path)


def test_deeply_nested_json_one_line(tmp_path: Path) -> None:
    path = tmp_path / "deep.json"
    path.write_text('{"name": ' + "[" * 100_000 + "]" * 100_000 + "}")
    with pytest.raises(ModelError, match=r"deep\.json: not valid JSON: nested too deeply"):
        read_robot_file(path)


# --------------------------------------------------------------------------- non-finite meshes

_STL = """solid t
facet normal 0 0 1
 outer loop
  vertex 0 0 0
  vertex 1 0 0
  vertex 0 1 0
 endloop
endfacet
facet normal 0 0 1
 outer loop
  vertex 0 0 1
  vertex {bad} 0 1
  vertex 0 1 1
 endloop
endfacet
facet normal 0 0 1
 outer loop
  vertex 0 0 2
  vertex 1 0 2
  vertex 0 1 2
 endloop
endfacet
endsolid t
"""


@pytest.mark.parametrize("bad", ["nan", "inf", "-inf"])
def test_nan_triangle_in_stl_refused(tmp_path: Path, bad: str) -> None:
    pytest.importorskip("trimesh")
    path = tmp_path / "bad.stl"
    path.write_text(_STL.format(bad=bad))
    with pytest.raises(ModelError) as exc:
        read_mesh_file(path, where="r.toml: obstacles[0].mesh")
    msg = str(exc.value)
    _one_line(msg, 300)
    assert msg.startswith("r.toml: obstacles[0].mesh: mesh file ")
    assert "triangle 1 (0-based, of 3) has a non-finite vertex" in msg and bad.lstrip("-") in msg
    path.write_text(_STL.format(bad="1"))
    assert len(read_mesh_file(path).faces) == 3  # the finite file reads


def test_nan_vertex_in_obj_refused_and_via_robot_file(tmp_path: Path) -> None:
    pytest.importorskip("trimesh")
    (tmp_path / "bad.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 nan\nf 1 2 3\nf 1 2 4\nf 2 3 4\n")
    d = _small_dict(obstacles=[{"name": "shelf", "mesh": "bad.obj"}])
    path = tmp_path / "r.json"
    path.write_text(json.dumps(d))
    with pytest.raises(ModelError) as exc:
        read_robot_file(path)
    msg = str(exc.value)
    _one_line(msg, 400)
    assert "obstacles[0].mesh" in msg and "bad.obj" in msg
    assert "triangle 1 (0-based, of 3) has a non-finite vertex 3 = [0.0, 0.0, nan] (2 triangles in all)" \
        in msg
