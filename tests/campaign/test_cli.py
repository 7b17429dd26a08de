"""``companion campaign`` bad input: one line on stderr, exit 2, nothing flown (no sockets)."""

from __future__ import annotations

from pathlib import Path

import pytest

from companion.cli import main


@pytest.mark.parametrize(("argv", "message"), [
    (["--homes", "0"], "companion campaign: error: argument --homes: must be >= 1 (got 0)"),
    (["--homes", "many"], "companion campaign: error: argument --homes: expected a whole number (got 'many')"),
    (["--workers", "41"], "companion campaign: --workers: must be 1..40 (instances 40 apart cannot run at once) "
                          "(got 41)"),
    (["--base-instance", "990", "--workers", "20"],
     "companion campaign: --base-instance: instances 990..1009 must lie within 0..999 (got 990)"),
    (["--speedup", "0"], "companion campaign: error: argument --speedup: must be 0.1..50 (got 0)"),
    (["--person-speedup", "90"], "companion campaign: error: argument --person-speedup: must be 0.1..50 (got 90)"),
    (["--json", "/nonexistent-dir/c.json"],
     "companion campaign: --json /nonexistent-dir/c.json: cannot write: No such file or directory"),
    (["--colour", "red"], "companion campaign: error: unrecognized arguments: --colour red"),
    (["replay", "x"], "companion campaign replay: error: argument seed: expected a whole number (got 'x')"),
])
def test_bad_input_is_one_line_and_exit_2(argv: list[str], message: str, capsys: pytest.CaptureFixture[str],
                                          tmp_path: Path) -> None:
    out = ["--out", str(tmp_path / "out")]
    assert main(["campaign", *argv, *out]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1] == message
    assert "Traceback" not in "\n".join(err)
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def test_an_unwritable_report_folder_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert main(["campaign", "--report", str(blocker / "report")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"companion campaign: --report {blocker / 'report'}: cannot write")
