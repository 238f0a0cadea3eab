"""``cablerobot view``: the figure's data, the command, and the HTML in a real headless browser.

The forces the figure colours are read back from its data (in Python and from the page's plotly
data through JavaScript) and compared with ``preload_forces`` computed here; the cable and pulley
traces are counted; the page must log no console error, its screenshot must not be blank, and the
time slider of a handling run must move the platform to the run's pose of that frame.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from tests.community_data import COMMUNITY

import cablerobot as cr

pytest.importorskip("plotly", reason="the view extra (plotly) is not installed")

from cablerobot.cli.main import main
from cablerobot.studies.handling import HandlingTrace
from cablerobot.studies.handling_io import save_trace_npz
from cablerobot.viz import build_scene
from cablerobot.viz.plotly_scene import scene_figure

POSE = [0.1, -0.2, 1.2, 0.0, 0.0, 0.1]


def _kinds(data: list[dict]) -> list[str]:
    return [(t.get("meta") or {}).get("kind") for t in data]


def _reference_forces(robot: cr.Robot, pose, eta: float) -> np.ndarray:
    return np.asarray(cr.preload_forces(robot, pose, cr.gravity_wrench(robot, pose), eta).forces)


# --------------------------------------------------------------------------- figure data


@pytest.mark.parametrize("name", ["copacabana", "planar4", "pointmass4"])
def test_figure_holds_one_trace_per_cable_and_pulley_with_the_computed_forces(name: str) -> None:
    from cablerobot.viz import default_pose

    robot = cr.load_robot(name)
    pose = default_pose(robot)
    fig = scene_figure(build_scene(robot, pose, eta=0.3)).to_plotly_json()
    data = fig["data"]
    kinds = _kinds(data)
    assert kinds.count("cable") == robot.m
    assert kinds.count("pulley") == int(np.sum(robot.pulley_radii > 0))
    assert kinds.count("cable_wrap") == int(np.sum(robot.pulley_radii > 0))
    ref = _reference_forces(robot, pose, 0.3)
    cables = sorted((t for t in data if t["meta"]["kind"] == "cable"), key=lambda t: t["meta"]["cable"])
    lo, hi = float(robot.f_min.min()), float(robot.f_max.max())
    for i, t in enumerate(cables):
        assert t["meta"]["cable"] == i + 1
        np.testing.assert_allclose(t["meta"]["force"], ref[i], rtol=0, atol=1e-9 * hi)
        np.testing.assert_allclose(np.asarray(t["line"]["color"], float), [ref[i], ref[i]], atol=1e-9 * hi)
        # the fixed colour axis: f_min .. f_max plus the slack and over-limit bands, for every cable
        assert t["line"]["cmin"] < lo and t["line"]["cmax"] > hi
        assert t["line"]["cmin"] == pytest.approx(lo - (t["line"]["cmax"] - hi))
        assert f"cable {i + 1}" in t["hovertemplate"] and f"{ref[i]:.1f} N" in t["hovertemplate"]
    # the caption names the pose and the wrench
    caption = fig["layout"]["annotations"][0]["text"]
    assert "A^T f" in caption and robot.name in caption


def test_figure_cable_ends_are_the_model_points() -> None:
    robot = cr.load_robot("copacabana")
    scene = build_scene(robot, POSE, eta=0.5)
    data = scene_figure(scene).to_plotly_json()["data"]
    geo = cr.cable_geometry(robot, POSE)
    for t in data:
        if t["meta"]["kind"] == "cable":
            i = t["meta"]["cable"] - 1
            got = np.column_stack([t["x"], t["y"], t["z"]]).astype(float)
            np.testing.assert_allclose(
                got, [geo.leaving_points[i], geo.platform_points[i]], rtol=0, atol=1e-12
            )


# --------------------------------------------------------------------------- command


def _run(argv: list[str], capsys) -> tuple[int, str, str]:
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def _synthetic_run(robot: cr.Robot, controller: str, k: int = 60) -> HandlingTrace:
    """A short made-up run: the platform moves on a line, forces are the exact preload at eta(t)."""
    t = np.linspace(0.0, 6.0, k)
    s = t / t[-1]
    poses = np.column_stack([0.3 * s, -0.2 * s, 0.9 + 0.4 * s, 0 * s, 0 * s, 0.15 * s])
    eta = np.where((t > 2.0) & (t < 4.0), 0.9, 0.2)
    w = cr.gravity_wrench(robot, poses)
    f = np.asarray(cr.preload_forces(robot, poses, w, eta).forces)
    if controller == "std":
        f = f * 1.1
    return HandlingTrace(
        controller=controller,
        t=t,
        pose_target=poses,
        pose_fk=poses,
        pose_true=poses,
        forces_true=f,
        forces_measured=f,
        forces_target=f if controller == "apc" else None,
        eta=eta,
        wrench_observed=w,
        feasible=np.ones(k, bool) if controller == "apc" else None,
        events={"load": 2.0, "unload": 4.0},
        exclude=((4.5, 5.0),),
    )


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, Path]:
    """The HTML of a static scene and of two runs side by side, written by the command."""
    robot = cr.load_robot("copacabana")
    d = tmp_path_factory.mktemp("view")
    runs = {c: save_trace_npz(d / f"handling_{c}.npz", _synthetic_run(robot, c)) for c in ("std", "apc")}
    out = {"static": d / "v.html", "png": d / "v.png", "log": d / "log.html", **runs}
    assert (
        main(
            [
                "view",
                "copacabana",
                "--pose",
                *map(str, POSE),
                "--eta",
                "0.8",
                "--out",
                str(out["static"]),
                "--png",
                str(out["png"]),
            ]
        )
        == 0
    )
    assert (
        main(
            [
                "view",
                "copacabana",
                "--log",
                str(runs["std"]),
                str(runs["apc"]),
                "--frames",
                "40",
                "--out",
                str(out["log"]),
            ]
        )
        == 0
    )
    return out


def test_html_is_self_contained(files) -> None:
    from html.parser import HTMLParser

    class Tags(HTMLParser):
        def __init__(self) -> None:
            super().__init__()
            self.external: list[tuple[str, dict]] = []

        def handle_starttag(self, tag: str, attrs: list) -> None:
            a = dict(attrs)
            if a.get("src") or (tag == "link" and a.get("href")):
                self.external.append((tag, a))

    for key in ("static", "log"):
        text = files[key].read_text("utf-8")
        parser = Tags()
        parser.feed(text)
        assert parser.external == []  # no script or stylesheet fetched
        assert len(text) > 1_000_000  # plotly.js inlined


def test_png_is_not_blank(files) -> None:
    import matplotlib.image as mpimg

    img = mpimg.imread(files["png"])[..., :3]
    assert img.shape[0] > 400 and img.shape[1] > 400
    assert float(np.std(img.mean(axis=2))) > 0.05
    q = (img.reshape(-1, 3) * 15.99).astype(int)
    colours = np.unique(q[:, 0] * 256 + q[:, 1] * 16 + q[:, 2])
    assert colours.size > 20  # cables in several colours, not one ink


def test_command_checks_before_computing(files, tmp_path, capsys) -> None:
    # an existing file needs --force; nothing is written
    code, _, err = _run(["view", "copacabana", "--out", str(files["static"])], capsys)
    assert code == 2 and err.count("\n") == 1 and "--force" in err
    # a run of another robot: one line naming the file and the mismatch
    html = tmp_path / "x.html"
    code, _, err = _run(["view", "planar4", "--log", str(files["std"]), "--out", str(html)], capsys)
    assert code == 2 and "8 cables" in err and "handling_std.npz" in err and not html.exists()
    code, _, err = _run(["view", "planar4", "--forces", "1", "2", "--out", str(html)], capsys)
    assert code == 2 and "4 cables, got 2" in err and not html.exists()
    code, _, err = _run(
        ["view", "copacabana", "--log", str(tmp_path / "nope.npz"), "--out", str(html)], capsys
    )
    assert code == 2 and "no such file" in err
    with pytest.raises(SystemExit):
        main(["view", "copacabana", "--eta", "0.5", "--forces", *["100"] * 8, "--out", str(html)])
    assert not html.exists()
    assert not list(tmp_path.glob(".cablerobot-*"))


def test_every_motion_pattern_and_a_community_robot(tmp_path, capsys) -> None:
    robots = ["planar4", "pointmass4", str(COMMUNITY / "wirex" / "IPAnema.wcrfx"),
              str(COMMUNITY / "caspr" / "Example_point_XZ")]
    for k, r in enumerate(robots):
        html = tmp_path / f"r{k}.html"
        code, out, err = _run(["view", r, "--eta", "0.4", "--out", str(html)], capsys)
        assert code == 0, err
        assert html.stat().st_size > 1_000_000 and "wrote" in out


def test_workspace_points_per_eta(tmp_path, capsys) -> None:
    ws = tmp_path / "ws"
    code, _, err = _run(
        [
            "workspace",
            "pointmass4",
            "--grid",
            "-1",
            "1",
            "5",
            "-0.6",
            "1.2",
            "5",
            "0.2",
            "2.2",
            "5",
            "--eta",
            "0.2",
            "0.8",
            "--no-figures",
            "--no-progress",
            "--workers",
            "1",
            "--out",
            str(ws),
        ],
        capsys,
    )
    assert code == 0, err
    html = tmp_path / "w.html"
    code, _, err = _run(
        ["view", "pointmass4", "--workspace", str(ws / "workspace.npz"), "--out", str(html)], capsys
    )
    assert code == 0, err
    z = np.load(ws / "workspace.npz")
    feasible = z["total_orientation_feasible"].reshape(2, -1)
    data = _page_data(html)
    wtraces = [t for t in data if (t.get("meta") or {}).get("kind") == "workspace"]
    assert [t["meta"]["eta"] for t in wtraces] == [0.2, 0.8]
    for e, t in enumerate(wtraces):
        assert t["meta"]["points"] == int(feasible[e].sum()) == len(t["x"])
        assert min(t["marker"]["color"]) >= 0.0  # feasible points have a margin >= 0


def _page_data(html: Path) -> list[dict]:
    """The figure's data as written into the page (the JSON passed to Plotly.newPlot)."""
    text = html.read_text("utf-8")
    start = text.index("Plotly.newPlot(")
    start = text.index("[", start)
    data, _ = json.JSONDecoder().raw_decode(text[start:])
    return data


# --------------------------------------------------------------------------- browser


@pytest.fixture(scope="module")
def browser():
    """One headless Chromium for the module (skips where none is installed)."""
    from cablerobot.viz.browser import find_chromium, start_chromium

    if find_chromium() is None:
        pytest.skip("no headless Chromium here (Debian: apt-get install chromium chromium-driver)")
    pytest.importorskip("selenium.webdriver", reason="selenium is not installed (test extra)")
    try:
        driver, profile = start_chromium(1000, 800)
    except Exception as exc:  # a browser that does not start is an environment problem: say so
        pytest.skip(f"headless Chromium did not start: {str(exc).splitlines()[0]}")
    yield driver
    driver.quit()
    shutil.rmtree(profile, ignore_errors=True)


def _open(driver, html: Path) -> None:
    from cablerobot.viz.browser import open_view

    driver.get_log("browser")  # drop what an earlier page logged
    open_view(driver, html)


def _severe(driver) -> list[str]:
    return [e["message"] for e in driver.get_log("browser") if e["level"] == "SEVERE"]


_READ = """
var g = document.querySelector('.js-plotly-plot');
return g.data.map(function (t) {
  var m = t.meta || {};
  return {kind: m.kind || null, cable: m.cable || null, force: (m.force === undefined ? null : m.force),
          color: (t.line && t.line.color && t.line.color.length) ? Array.from(t.line.color) : null,
          x: t.x ? Array.from(t.x) : null, y: t.y ? Array.from(t.y) : null, z: t.z ? Array.from(t.z) : null};
});
"""


def _screenshot_std(driver) -> float:
    import io

    import matplotlib.image as mpimg

    img = mpimg.imread(io.BytesIO(driver.get_screenshot_as_png()), format="png")[..., :3]
    return float(np.std(img.mean(axis=2)))


@pytest.mark.slow  # ~5 s: Chromium parses plotly.js and draws in software WebGL
def test_browser_static_scene(browser, files) -> None:
    _open(browser, files["static"])
    assert _severe(browser) == []
    fetched = browser.execute_script("return performance.getEntriesByType('resource').map(e => e.name)")
    assert [u for u in fetched if not u.startswith(("file:", "data:", "blob:"))] == []
    traces = browser.execute_script(_READ)
    kinds = [t["kind"] for t in traces]
    robot = cr.load_robot("copacabana")
    assert kinds.count("cable") == robot.m and kinds.count("pulley") == robot.m
    ref = _reference_forces(robot, np.array(POSE), 0.8)
    for t in traces:
        if t["kind"] == "cable":
            i = t["cable"] - 1
            assert t["force"] == pytest.approx(ref[i], abs=1e-9 * 700)
            assert t["color"] == pytest.approx([ref[i], ref[i]], abs=1e-9 * 700)
    assert browser.execute_script("return !!document.querySelector('.js-plotly-plot canvas')")
    assert _screenshot_std(browser) > 0.03


@pytest.mark.slow  # ~7 s: two 3-D scenes with 40 frames in software WebGL
def test_browser_slider_moves_the_platform(browser, files) -> None:
    _open(browser, files["log"])
    assert _severe(browser) == []
    robot = cr.load_robot("copacabana")
    before = browser.execute_script(_READ)
    kinds = [t["kind"] for t in before]
    assert kinds.count("cable") == 2 * robot.m and kinds.count("pulley") == 2 * robot.m  # two runs
    steps = browser.execute_script(
        "return document.querySelector('.js-plotly-plot').layout.sliders[0].steps.length"
    )
    assert steps == 40
    # do what the slider does on its step 30: animate to that step's frame with that step's arguments
    from cablerobot.viz.browser import go_to_frame

    go_to_frame(browser, 30)
    after = browser.execute_script(_READ)
    assert _severe(browser) == []
    run = _synthetic_run(robot, "std")
    t_frame = np.linspace(run.t[0], run.t[-1], 40)[30]
    k = int(np.argmin(np.abs(run.t - t_frame)))
    want = cr.cable_geometry(robot, run.pose_true[k]).platform_points
    idx = next(j for j, t in enumerate(after) if t["kind"] == "platform_anchors")  # the first run's
    got = np.column_stack([after[idx]["x"], after[idx]["y"], after[idx]["z"]])
    old = np.column_stack([before[idx]["x"], before[idx]["y"], before[idx]["z"]])
    assert np.max(np.abs(got - old)) > 0.05  # it moved
    np.testing.assert_allclose(got, want, atol=1e-4)  # frames keep 0.1 mm
    # the cables follow: the first run's cable 1 ends at the platform anchor, coloured by the run's force
    cab = next(t for t in after if t["kind"] == "cable")
    assert cab["x"][-1] == pytest.approx(want[0, 0], abs=1e-4)
    assert cab["color"][0] == pytest.approx(run.forces_true[k, 0], rel=1e-9)
    assert _screenshot_std(browser) > 0.03


def test_missing_plotly_is_one_line_naming_the_extra(tmp_path, capsys, monkeypatch) -> None:
    import sys

    monkeypatch.setitem(sys.modules, "plotly", None)
    monkeypatch.setitem(sys.modules, "plotly.graph_objects", None)
    html = tmp_path / "v.html"
    code, _, err = _run(["view", "copacabana", "--out", str(html)], capsys)
    assert code == 2 and "cablerobot[view]" in err and err.count("\n") == 1 and not html.exists()


def test_view_of_a_real_handling_run(tmp_path, capsys) -> None:
    from cablerobot.studies.handling_io import load_trace_npz

    run = tmp_path / "run"
    code, _, err = _run(
        ["handling", "--scenario", "handling_short", "--duration", "6", "--no-progress", "--out", str(run)],
        capsys,
    )
    assert code == 0, err
    html, png = tmp_path / "log.html", tmp_path / "log.png"
    logs = [str(run / "handling_std.npz"), str(run / "handling_apc.npz")]
    code, _, err = _run(
        ["view", "copacabana", "--log", *logs, "--frames", "30", "--out", str(html), "--png", str(png)],
        capsys,
    )
    assert code == 0, err
    data = _page_data(html)
    runs = [(t.get("meta") or {}).get("run") for t in data if (t.get("meta") or {}).get("kind") == "cable"]
    assert runs == ["STD"] * 8 + ["APC"] * 8
    # the first frame shows the first sample of each run: colours are the logged true forces
    apc = load_trace_npz(logs[1])
    cables = [t for t in data if (t.get("meta") or {}).get("kind") == "cable" and t["meta"]["run"] == "APC"]
    got = [t["line"]["color"][0] for t in sorted(cables, key=lambda t: t["meta"]["cable"])]
    np.testing.assert_allclose(got, apc.forces_true[0], rtol=1e-12)
    assert png.stat().st_size > 10_000


def test_a_failed_png_leaves_no_html(tmp_path, capsys, monkeypatch) -> None:
    import cablerobot.viz.png as png_mod

    def broken(*args, **kwargs):
        raise OSError("disk full (simulated)")

    monkeypatch.setattr(png_mod, "save_png", broken)
    html, png = tmp_path / "v.html", tmp_path / "v.png"
    code, _, err = _run(["view", "planar4", "--out", str(html), "--png", str(png)], capsys)
    assert code == 2 and "disk full" in err
    assert list(tmp_path.iterdir()) == []  # neither file, no temporary left


def test_png_colours_of_cables_on_and_beyond_the_limits() -> None:
    from matplotlib.colors import to_rgba

    from cablerobot.viz.png import cable_colors
    from cablerobot.viz.scene import FORCE_COLORS, OVER_COLOR, SLACK_COLOR

    robot = cr.load_robot("copacabana")
    f = np.full(robot.m, 375.0)  # the middle of 50 .. 700 N
    f[0], f[1], f[2], f[3] = robot.f_max[0], robot.f_min[1], robot.f_min[2] - 5.0, robot.f_max[3] + 5.0
    colors = cable_colors(build_scene(robot, POSE, forces=f))
    np.testing.assert_allclose(colors[0], to_rgba(FORCE_COLORS[-1]), atol=2e-3)  # on f_max: yellow, not red
    np.testing.assert_allclose(colors[1], to_rgba(FORCE_COLORS[0]), atol=2e-3)  # on f_min: purple, not grey
    assert colors[2] == to_rgba(SLACK_COLOR) and colors[3] == to_rgba(OVER_COLOR)
    assert colors[4] not in (to_rgba(SLACK_COLOR), to_rgba(OVER_COLOR))
