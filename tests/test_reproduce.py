"""The paper-claims checks on hand-made summaries, the HTML writer, and ``reproduce --quick``."""

from __future__ import annotations

import copy
import json
import re
import sys
from pathlib import Path

import numpy as np
import pytest

from cablerobot import load_robot
from cablerobot.studies.handling_summary import compare_controllers, summarize_trace
from cablerobot.studies.reproduce import CLAIM_KEYS, check_claims, format_claims, markdown_to_html

sys.path.insert(0, str(Path(__file__).parent))
from test_handling_study import make_trace

ROBOT = load_robot("copacabana")


def path_summary(limit_exact=(2.1, 2.1, 2.1), limit_slsqp=2.09, diff=3e-10, bad=0, gap=False):
    series = []
    for eta, lim in zip((0.2, 0.5, 0.8), limit_exact, strict=True):
        ranges = [[0.25, 1.0], [1.2, lim]] if gap else [[0.25, lim]]
        series.append({"label": f"exact eta={eta:g}", "method": "exact", "eta": eta, "every": 1,
                       "feasible_ranges": ranges})
        series.append({"label": f"slsqp eta={eta:g}", "method": "slsqp", "eta": eta, "every": 10,
                       "feasible_ranges": [[0.25, limit_slsqp]]})
    series.append({"label": "cf", "method": "cf", "eta": None, "every": 1, "feasible_ranges": [[0.4, 1.8]]})
    return {"axis": "z", "step": 0.001, "end": [0, 0, 3.0, 0, 0, 0], "series": series,
            "feasibility_limits": [0.25, limit_exact[0]],
            "apc_vs_cf": {"eta": 0.5, "cf_feasible_poses": 1400, "max_abs_diff_N": diff,
                          "exact_infeasible_where_cf_feasible": bad}}


def handling_summary(std_low=0.2, apc_low=0.0, apc_pos=0.004, std_pos=0.004):
    k = 1000
    tar = np.tile([0.0, 0.0, 1.0, 0.0, 0.0, 0.0], (k, 1))
    f_std = np.full((k, 8), 300.0)
    f_std[: int(std_low * k), 3] = 20.0
    f_apc = np.full((k, 8), 300.0)
    f_apc[: int(apc_low * k), 2] = 30.0  # 20 N below f_min
    f_apc[900:, 1] = 50.0  # exactly at f_min: inside
    f_apc[500:550, 4:] = 760.0  # jam, t = 5.00 .. 5.49 s
    fk_std, fk_apc = tar.copy(), tar.copy()
    fk_std[:, 0] += std_pos
    fk_apc[:, 0] += apc_pos
    fk_std[:, 5] += 0.001
    fk_apc[:, 5] += 0.001
    jam = ((4.995, 5.495),)
    # the claim judges the true forces; measured ones carry a bias that must not count
    std = summarize_trace(ROBOT, make_trace("std", forces_true=f_std, forces_measured=f_std - 8.0,
                                            pose_fk=fk_std, exclude=jam))
    apc = summarize_trace(ROBOT, make_trace("apc", forces_true=f_apc, forces_measured=f_apc - 8.0,
                                            pose_fk=fk_apc, exclude=jam))
    return {"controllers": {"std": std, "apc": apc}, "apc_vs_std": compare_controllers(std, apc)}


def verdicts(path, hand):
    return {c.key: c.reproduced for c in check_claims(path, hand)}


def test_all_claims_reproduced_on_good_summaries():
    claims = check_claims(path_summary(), handling_summary())
    assert [c.key for c in claims] == list(CLAIM_KEYS)
    assert all(c.reproduced for c in claims), format_claims(claims)
    c = {c.key: c for c in claims}
    assert c["feasibility_limit"].numbers["limit"] == pytest.approx(2.1)
    assert c["std_below_fmin_apc_inside"].numbers["std_share_any_below_f_min"] == pytest.approx(0.2)
    assert c["std_below_fmin_apc_inside"].numbers["apc_share_any_outside_limits_outside_jam"] == 0.0
    # the biased measured forces of cable 2 (42 N) are reported, not judged
    assert c["std_below_fmin_apc_inside"].numbers["measured_apc_share_any_outside_limits_outside_jam"] == \
        pytest.approx(100 / 950)
    # the jam shows in the overall maximum but not outside the window
    assert c["std_below_fmin_apc_inside"].numbers["apc_max_force_N"] == 760.0
    assert c["std_below_fmin_apc_inside"].numbers["apc_max_force_outside_jam_N"] == 300.0
    assert "cables [5, 6, 7, 8]" in c["std_below_fmin_apc_inside"].evidence
    assert c["apc_pose_within_std"].numbers["ratios_fk"]["position_max_m"] == pytest.approx(1.0)


@pytest.mark.parametrize(
    ("path_kw", "hand_kw", "failing"),
    [
        ({"diff": 0.5}, {}, "eta_half_equals_cf"),
        ({"bad": 3}, {}, "eta_half_equals_cf"),
        ({"limit_exact": (2.1, 2.3, 2.1)}, {}, "feasibility_limit"),  # limit depends on eta
        ({"limit_exact": (3.0, 3.0, 3.0), "limit_slsqp": 3.0}, {}, "feasibility_limit"),  # none inside
        ({"limit_slsqp": 2.05}, {}, "feasibility_limit"),  # SLSQP disagrees by more than its spacing
        ({"gap": True}, {}, "feasibility_limit"),  # infeasible between 1.0 and 1.2: not "up to z_0"
        ({}, {"std_low": 0.0}, "std_below_fmin_apc_inside"),
        ({}, {"std_low": 0.05}, "std_below_fmin_apc_inside"),  # 5 % of the time is not "often"
        ({}, {"apc_low": 0.05}, "std_below_fmin_apc_inside"),
        ({}, {"apc_pos": 0.007}, "apc_pose_within_std"),  # 1.75x STD
    ],
)
def test_each_claim_can_fail(path_kw, hand_kw, failing):
    v = verdicts(path_summary(**path_kw), handling_summary(**hand_kw))
    assert v[failing] is False
    assert all(ok for k, ok in v.items() if k != failing)


def test_claims_undecided_without_data():
    p = path_summary()
    p["apc_vs_cf"] = {"eta": 0.5, "note": "needs methods exact and cf and eta 0.5"}
    h = copy.deepcopy(handling_summary())
    del h["controllers"]["std"], h["apc_vs_std"]
    v = verdicts(p, h)
    assert v["eta_half_equals_cf"] is None and v["apc_pose_within_std"] is None
    assert v["std_below_fmin_apc_inside"] is None


def test_markdown_to_html_escapes_and_lists():
    text = "# A <b>\n\n1. **ok** x\n   - numbers: 3 < 4\n2. two\n\n![fig](a.png)\n\npara *it* `c`"
    out = markdown_to_html(text)
    assert "<h1>A &lt;b&gt;</h1>" in out and "<b>" not in out  # raw HTML is escaped
    first = out.split("<ol>\n<li>", 1)[1]
    assert first.startswith("<strong>ok</strong> x\n<ul>\n<li>numbers: 3 &lt; 4</li>")  # nested list
    assert "<li>two</li>" in out
    assert '<img src="a.png"' in out and "<em>it</em>" in out and "<code>c</code>" in out


def _external_refs(page: str) -> list[str]:
    """Every src/href of the page that is not a data URI or an in-page anchor."""
    refs = re.findall(r"""(?:src|href)\s*=\s*["']([^"']*)["']""", page, flags=re.I)
    return [r for r in refs if not r.startswith(("data:", "#"))]


def test_markdown_to_html_embeds_figures_and_renders_tables(tmp_path):
    import base64

    pngs = {}
    for k, name in enumerate(("one.png", "two words.png")):
        pngs[name] = b"\x89PNG\r\n\x1a\n" + bytes([k]) * (50 + k)  # distinct contents
        (tmp_path / name).write_bytes(pngs[name])
    text = ("# R\n\n![first](one.png)\n\n| a | b |\n|---|---|\n| 1 | 2 |\n| 3 | 4 |\n\n"
            "![second](two%20words.png)\n")
    page = markdown_to_html(text, base=tmp_path)
    srcs = re.findall(r'<img src="([^"]+)"', page)
    assert [base64.b64decode(s.split(",", 1)[1]) for s in srcs] == list(pngs.values())
    assert all(s.startswith("data:image/png;base64,") for s in srcs)
    assert _external_refs(page) == []
    assert page.count("<tr>") == 3 and page.count("<td>") == 4 and "<th>a</th>" in page
    # an image that is no file of the folder stays a link, with one warning
    with pytest.warns(UserWarning, match="missing.png"):
        page = markdown_to_html("![x](missing.png)", base=tmp_path)
    assert '<img src="missing.png"' in page


def test_markdown_to_html_names_the_extra_without_markdown_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "markdown_it", None)
    with pytest.raises(ImportError, match=r"cablerobot\[report\]"):
        markdown_to_html("# x")


@pytest.mark.slow
def test_reproduce_quick_writes_report_backed_by_summary(tmp_path):
    from cablerobot.cli.main import main

    out = tmp_path / "rep"
    assert main(["reproduce", "--quick", "--no-progress", "--out", str(out)]) == 0
    for name in ("report.md", "report.html", "summary.json", "path_study.png", "handling.png",
                 "preload_tradeoff.png", "handling_std.npz", "handling_apc.npz"):
        assert (out / name).stat().st_size > 0, name
    summary = json.loads((out / "summary.json").read_text())
    report = (out / "report.md").read_text()
    claims_md = report.split("## Claims of the paper")[1].split("\n## ")[0]
    assert [c["key"] for c in summary["claims"]] == list(CLAIM_KEYS)
    for c in summary["claims"]:
        assert f"`{c['key']}`" in claims_md
        assert c["reproduced"] in (True, False, None)
    # numbers in the claims section come from summary.json
    c = {c["key"]: c for c in summary["claims"]}
    diff = c["eta_half_equals_cf"]["numbers"]["max_abs_diff_N"]
    assert f"{diff:.4g} N" in claims_md
    std_share = summary["handling"]["controllers"]["std"]["forces_true"]["share_any_below_f_min"]
    assert f"STD below f_min {100 * std_share:.2f} %" in claims_md
    r = summary["handling"]["apc_vs_std"]["pose_error_fk"]["position_max_m"]
    assert f"ratio {r:.3g}" in claims_md
    assert re.search(r"\d+ of 4 reproduced", report)
    figures = ("robot.png", "path_study.png", "handling.png", "preload_tradeoff.png")
    for img in figures:
        assert f"]({img})" in report
    assert report.index("](robot.png)") < report.index("## Claims of the paper")  # the robot on top
    # the HTML holds every figure of the report as a data URI, byte for byte, and fetches nothing
    import base64

    page = (out / "report.html").read_text()
    srcs = re.findall(r'<img src="([^"]+)"', page)
    assert [base64.b64decode(s.split(",", 1)[1]) for s in srcs] == [(out / f).read_bytes() for f in figures]
    assert _external_refs(page) == []
    n_tables = len(re.findall(r"^\|(?:\s*:?-+:?\s*\|)+\s*$", report, flags=re.M))  # separator rows
    assert n_tables > 0 and page.count("<table>") == n_tables


def test_info_out_writes_summary_with_robot_picture_on_top(tmp_path, capsys):
    from matplotlib.image import imread

    from cablerobot.cli.info import format_robot_summary
    from cablerobot.cli.main import main

    out = tmp_path / "info"
    assert main(["info", "planar4", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    text = format_robot_summary(load_robot("planar4"))
    assert printed.startswith(text)
    md = (out / "info.md").read_text()
    assert md.index("](robot.png)") < md.index(text)  # the picture on top, then the summary
    assert (out / "info.txt").read_text() == text + "\n"
    img = imread(out / "robot.png")
    assert img.ndim == 3 and img.shape[0] > 200 and float(img[..., :3].std()) > 0.05  # not blank
    # a second run needs --force, and the folder is left as it was
    assert main(["info", "planar4", "--out", str(out)]) == 2
    assert sorted(p.name for p in out.iterdir()) == ["info.md", "info.txt", "robot.png"]
    assert main(["info", "planar4", "--out", str(out), "--force"]) == 0
