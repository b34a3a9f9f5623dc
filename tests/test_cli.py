"""The command line (`twolink-edu`, `python -m twolink_edu`) and the quick-mode flag."""

import subprocess
import sys

import pytest

from twolink_edu import config
from twolink_edu.cli import main


def test_reproduce_writes_figures(tmp_path, capsys):
    assert main(["reproduce", "fig4", "table1", "--out", str(tmp_path), "--no-progress"]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fig4.pdf", "fig4.png", "table1.pdf", "table1.png"]
    assert "fig4.png" in capsys.readouterr().out


def test_evaluate_prints_the_summary(capsys):
    assert main(["evaluate", "--policy", "ik", "--episodes", "3"]) == 0
    assert "success 100.0%" in capsys.readouterr().out


def test_errors_are_messages_not_tracebacks(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    assert main(["reproduce", "fig4", "--out", str(blocker / "sub"), "--no-progress"]) == 2
    assert "twolink-edu: error:" in capsys.readouterr().err
    assert main(["evaluate", "--episodes", "0"]) == 2
    with pytest.raises(SystemExit):
        main(["reproduce", "fig99"])


def test_python_dash_m_runs():
    out = subprocess.run([sys.executable, "-m", "twolink_edu", "--help"], capture_output=True, text=True, check=True)
    assert "reproduce" in out.stdout and "evaluate" in out.stdout


@pytest.mark.parametrize("value,expected", [("1", True), ("0", False), ("", False), ("yes", True)])
def test_quick_flag_parsing(monkeypatch, value, expected):
    monkeypatch.setenv("TWOLINK_EDU_QUICK", value)
    assert config._flag("TWOLINK_EDU_QUICK") is expected


def test_quick_flag_rejects_junk(monkeypatch):
    monkeypatch.setenv("TWOLINK_EDU_QUICK", "maybe")
    with pytest.raises(ValueError, match="set it to 1"):
        config._flag("TWOLINK_EDU_QUICK")
