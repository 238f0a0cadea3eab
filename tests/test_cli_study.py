"""``cablerobot study``: files written, summary consistent with the CSV, usage errors."""

from __future__ import annotations

import csv
import json
import math

import pytest

from cablerobot.cli.main import main

FAST = ["--from", "0", "0", "0.5", "0", "0", "0", "--to", "0", "0", "2.9", "0", "0", "0", "--step", "0.1",
        "--methods", "exact,slsqp,cf,icf", "--slsqp-every", "4", "--no-progress"]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("study")
    code = main(["study", *FAST, "--out", str(out), "--force"])
    assert code == 0
    return out


def test_writes_four_files_with_methods(run_dir):
    # --methods compares the methods: methods.png beside the three files of the default study
    assert sorted(p.name for p in run_dir.iterdir()) == ["methods.png", "path_study.csv", "path_study.png",
                                                         "summary.json"]
    for name in ("path_study.png", "methods.png"):
        png = (run_dir / name).read_bytes()
        assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 20_000


def test_summary_matches_csv(run_dir):
    summary = json.loads((run_dir / "summary.json").read_text())
    with (run_dir / "path_study.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert summary["n_poses"] == len(rows) == 25
    assert summary["limits_N"] == [50.0, 700.0]  # copacabana's limits, as in the paper
    assert summary["etas"] == [0.2, 0.5, 0.8]
    labels = [r["label"] for r in summary["series"]]
    assert labels == ["exact eta=0.2", "exact eta=0.5", "exact eta=0.8", "slsqp eta=0.2", "slsqp eta=0.5",
                      "slsqp eta=0.8", "cf", "icf"]
    for r in summary["series"]:
        key = r["label"].replace(" eta=", "_eta")
        flags = [row[f"{key}_feasible"] for row in rows]
        computed = [f for f in flags if f != ""]
        assert len(computed) == r["poses_computed"]
        assert computed.count("1") == r["feasible_poses"]
        if r["first_infeasible"] is not None:
            k = r["first_infeasible"]["pose"]
            assert int(rows[k]["pose (from 0)"]) == k
            assert flags[k] == "0" and "0" not in flags[:k]
            assert math.isclose(float(rows[k]["z"]), r["first_infeasible"]["z"], abs_tol=1e-12)
    # eta = 0.5 equals CF where CF is feasible, read back from the CSV (12 significant digits)
    worst = 0.0
    for row in rows:
        if row["cf_feasible"] == "1":
            for i in range(1, 9):  # cables numbered from 1
                worst = max(worst, abs(float(row[f"exact_eta0.5_f{i}"]) - float(row[f"cf_f{i}"])))
    assert worst < 1e-8
    assert summary["apc_vs_cf"]["max_abs_diff_N"] <= 1e-9
    assert len(summary["solver_agreement"]) == 3


def test_prints_markdown_table(tmp_path, capsys):
    code = main(["study", *FAST, "--methods", "exact,cf", "--eta", "0.5", "--out", str(tmp_path / "o")])
    assert code == 0
    out = capsys.readouterr().out
    assert "| series |" in out and "| exact eta=0.5 |" in out and "feasibility limit" in out


def test_refuses_non_empty_out(run_dir, capsys):
    code = main(["study", *FAST, "--out", str(run_dir)])
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--force" in err


@pytest.mark.parametrize("extra, match", [
    (["--limits", "700", "50"], "--limits"),
    (["--limits", "-5", "700"], "--limits"),
    (["--eta", "1.5"], "--eta"),
    (["--eta", "0.2", "-0.1"], "--eta"),
    (["--methods", "exact,simplex"], "simplex"),
    (["--to", "0", "0", "3"], "--to expects 6"),
    (["--from", "0", "0", "nan", "0", "0", "0"], "--from"),
    (["--step", "-1"], "step"),
    (["--payload", "-1"], "payload"),
    (["--cobyla-every", "0"], "cobyla_every"),
    (["--methods", "exact,cfee,nope"], "choose from exact,slsqp,cobyla,cf,icf,cfee,acfee,puncture"),
    (["--methods", "cf,cf"], "twice"),
    (["--every", "dykstra=0"], "--every"),
    (["--every", "nope=3"], "nope"),
    (["--methods", "p_norm", "--p", "0.5"], "--p"),
    (["--every", "dykstra"], "--every"),
])
def test_bad_options_exit_2(tmp_path, capsys, extra, match):
    out = tmp_path / "o"
    code = main(["study", *FAST, *extra, "--out", str(out)])
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("cablerobot: error:") and match in err
    assert not out.exists() or not any(out.iterdir())


def test_degrees(tmp_path):
    out = tmp_path / "deg"
    code = main(["study", "--from", "0", "0", "1", "0", "0", "0", "--to", "0", "0", "1", "0", "0", "10",
                 "--degrees", "--step", "0.05", "--methods", "exact,cf", "--eta", "0.5", "--no-progress",
                 "--out", str(out)])
    assert code == 0
    with (out / "path_study.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert math.isclose(float(rows[-1]["gamma"]), math.radians(10.0), rel_tol=1e-10)
    assert len(rows) == math.ceil(math.radians(10.0) / 0.05) + 1


def test_barycentre_needs_redundancy_2(tmp_path, capsys):
    out = tmp_path / "o"
    code = main(["study", "planar4", "--methods", "cf,barycentre", "--no-progress", "--out", str(out)])
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "barycentre needs redundancy 2" in err and "redundancy 1" in err
    assert not out.exists() or not any(out.iterdir())
