"""Fuzzing the command line: bad robot files, bad poses, random argument lists.

Property: ``cablerobot.cli.main.main(argv)`` returns 0, or returns 2 with exactly
one line ``cablerobot: error: ...`` on stderr (plus ``cablerobot: warning:``
lines), or argparse exits with code 2 (usage and one ``error:`` line) or 0
(``--help``). Never a traceback, never another exception.
"""

from __future__ import annotations

import contextlib
import io

import pytest
from hypothesis import given
from hypothesis import strategies as st

from cablerobot.cli.main import main

from . import strategies as fz


def _run(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = main(argv)
        except SystemExit as exc:  # argparse: usage errors (2) and --help (0)
            rc = exc.code if isinstance(exc.code, int) else 2
            assert rc in (0, 2), f"argparse exit {exc.code!r} for {argv}"
            assert "Traceback" not in err.getvalue()
            if rc == 2:
                assert "error:" in err.getvalue().strip().splitlines()[-1], err.getvalue()
            return -rc if rc else -100, out.getvalue(), err.getvalue()
        except Exception as exc:  # the property: nothing escapes main
            pytest.fail(f"main({argv}) raised {type(exc).__name__}: {exc}")
    return rc, out.getvalue(), err.getvalue()


def _check_result(argv: list[str], rc: int, out: str, err: str) -> None:
    assert "Traceback" not in err and "Traceback" not in out
    if rc < 0:  # argparse handled it
        return
    lines = [ln for ln in err.splitlines() if not ln.startswith("cablerobot: warning:")]
    if rc == 0:
        assert out.strip(), f"no output for {argv}"
        assert not lines, err
        return
    assert rc == 2, f"exit code {rc} for {argv}"
    assert len(lines) == 1 and lines[0].startswith("cablerobot: error: "), err
    assert "nan" not in out.lower() or "nan" in " ".join(argv).lower()


@fz.examples(30)
@given(name=st.sampled_from(fz.BUNDLED), suffix=st.sampled_from([".toml", ".json"]), data=st.data())
def test_cli_info_on_mutated_files(tmp_path, name, suffix, data):
    doc = data.draw(fz.mutated_document(fz.base_dict(name), allow_none=suffix == ".json"))
    text = fz.to_toml(doc) if suffix == ".toml" else fz.to_json(doc)
    if text is None:
        text = fz.to_toml(fz.base_dict(name))
    path = tmp_path / f"robot{suffix}"
    path.write_text(text, "utf-8")
    argv = ["info", str(path)]
    _check_result(argv, *_run(argv))


_NUMBER_TOKENS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.sampled_from(["nan", "inf", "-inf", "1e999", "1e12", "1e13", "abc", "", "0x1", "--", "-1e300", "1,5"]),
    st.integers(-10, 10).map(str),
)


@fz.examples(60)
@given(robot=st.sampled_from([*fz.BUNDLED, "nope", "copacabana.toml", "/", ".", "x.wcrfx"]),
       pose=st.lists(_NUMBER_TOKENS, min_size=0, max_size=8),
       degrees=st.booleans(), model=st.sampled_from([None, "pulley", "standard", "bogus"]))
def test_cli_kinematics_random_poses(robot, pose, degrees, model):
    argv = ["kinematics", robot, "--pose", *pose]
    if degrees:
        argv.append("--degrees")
    if model is not None:
        argv += ["--model", model]
    _check_result(argv, *_run(argv))


_TOKENS = ["info", "kinematics", "copacabana", "planar4", "pointmass4", "--pose", "--degrees", "--model",
           "pulley", "0", "1", "0.5", "nan", "-1", "--version", "bogus", "--bogus", "", "-", "--", "x.toml",
           "90", "1e4", "--motion-pattern", "3T", "2T", "--cable-set"]


@fz.examples(60)
@given(argv=st.lists(st.sampled_from(_TOKENS), min_size=0, max_size=10))
def test_cli_random_argument_lists(argv):
    _check_result(argv, *_run(argv))


def test_cli_error_is_one_line_for_a_bad_file(tmp_path):
    """A concrete case of the property above (guards the harness itself)."""
    path = tmp_path / "bad.toml"
    path.write_text("format = 'cablerobot-robot/1'\nname = 'x'\n", "utf-8")
    rc, _out, err = _run(["info", str(path)])
    assert rc == 2 and err.count("\n") == 1 and "bad.toml" in err, err
