"""``python -m services.tools.prose_assertions``: which assertions match a CLI run's text."""

from __future__ import annotations

from pathlib import Path

from services.tools.prose_assertions import count

SAMPLE = """
import json, re


def _run(*args: str) -> tuple[int, str, str]:
    return 0, "", ""


def test_sample(capsys) -> None:
    code, stdout, stderr = run_cli("calibrate", "d.json")
    assert "fit check    GO" in stdout  # prose on stdout
    assert json.loads(stdout)["fit_check"]["verdict"] == "go"  # structured: not counted
    assert code == 0 and stderr.startswith("grindcell: error:")  # prose on stderr
    code, out, err = _run("plan")
    assert re.search("planned +40", out)  # through a module helper
    result = runner.invoke(app, ["x"])
    assert "wrote" in result.output and code == 0
    captured, _ = capsys.readouterr()
    assert captured.count("\\n") == 1
    assert code == 0  # no text at all
"""


def test_counts_string_tests_on_cli_text_and_not_parsed_json(tmp_path: Path) -> None:
    (tmp_path / "test_sample.py").write_text(SAMPLE, encoding="utf-8")
    name = str(tmp_path / "test_sample.py")
    assert count(tmp_path, None, {"stdout", "stderr", "output", "out", "err"}, False)[name] == 5
    assert count(tmp_path, 0, {"stdout", "output", "out"}, False)[name] == 4
    assert count(tmp_path, 1, {"stderr", "err"}, False)[name] == 1
