"""The import graph between packages (``python -m services.tools.layers``): nothing from libcal
upward, no service in the contracts, and the CLI not importing the gateway."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from services.tools.layers import ROOT, import_graph, module_imports, violations


def test_the_repository_keeps_its_layers() -> None:
    edges = import_graph()
    assert edges["libcal"] == set()
    assert not any(t.startswith("services") for t in edges["schemas"])
    assert not any(t == "services.gateway" for t in edges["services.cli"])
    # The gateway is above the workflows and the report, never the other way round.
    assert "services.gateway" not in edges["services.workflows"] | edges["services.report"]
    assert violations(edges) == []


def test_the_report_renders_and_estimates_nothing() -> None:
    """services/report draws what services.workflows.report_figures computed: no estimator in it."""
    imported = {m for p in (ROOT / "services" / "report").rglob("*.py") for m in module_imports(p)}
    estimators = (
        "libcal.identification",
        "libcal.fitting",
        "services.workflows.scans",
        "services.workflows.archived",
    )
    assert "services.workflows.report_figures" in imported
    assert sorted(m for m in imported if m.startswith(estimators)) == []


def _tree(root: Path, files: dict[str, str]) -> Path:
    for name, text in files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return root


def test_a_planted_edge_is_found_lazy_and_relative_imports_included(tmp_path: Path) -> None:
    root = _tree(
        tmp_path,
        {
            "libcal/__init__.py": "",
            "libcal/bad.py": "def f():\n    from schemas.x import Y\n",
            "schemas/__init__.py": "from . import x\n",
            "schemas/x.py": "",
            "services/__init__.py": "",
            "services/cli/__init__.py": "",
            "services/cli/cmd.py": "from ..gateway import app\n",
            "services/gateway/__init__.py": "",
            "services/gateway/app.py": "import libcal\n",
        },
    )
    edges = import_graph(root)
    assert edges["libcal"] == {"schemas"}
    assert edges["services.cli"] == {"services.gateway"}
    assert edges["services.gateway"] == {"libcal"}
    assert violations(edges) == [
        "libcal → schemas: libcal is the pure numerical library",
        "services.cli → services.gateway: the CLI starts the gateway as a process",
    ]


def test_the_tool_prints_the_graph_and_exits_0() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "services.tools.layers", "--json"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=False,
        timeout=60,
    )
    assert proc.returncode == 0, proc.stderr
    graph = json.loads(proc.stdout)
    assert graph["violations"] == [] and graph["edges"]["libcal"] == []
    assert "services.workflows" in graph["edges"]["services.cli"]
