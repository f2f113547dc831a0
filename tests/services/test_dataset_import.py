"""``grindcell dataset import`` and the checks before a fit is believed, on CSVs this test made.

The measurements come from ``measurement_csv`` (FK written there from the robot file's DH table,
not libcal's simulate). Every refusal asserts its message, its exit code and that nothing was
written.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from cli_helpers import run_cli, tree
from measurement_csv import ROBOT_FILE, Measured, measure, robot_rows, write_csv

from schemas.calibration import CalibrationResultDocument
from services.io import load_dataset, load_document

ROBOT = "abb-irb6650s"
POSES = 60


@pytest.fixture(scope="module")
def measured() -> Measured:
    """60 poses of an IRB6650S-class cell with the project's noise."""
    return measure(POSES, seed=11)


def _import(csv: Path, out: Path, *extra: str) -> tuple[int, str, str]:
    return run_cli("dataset", "import", csv, "--robot", ROBOT, "-o", out, *extra)


def test_kuka_abc_in_degrees_imports_and_calibrates_go(measured: Measured, tmp_path: Path) -> None:
    csv = write_csv(tmp_path / "m.csv", measured, joint="a", angle="deg", suffix=True, kuka=True)
    code, out, err = _import(csv, tmp_path / "d.json", "--json")
    assert code == 0, err
    assert f"poses        {POSES} on {ROBOT}" in err and "kuka-abc" in err
    assert "joint reading q1   deg" in err and json.loads(out)["output"] == str(tmp_path / "d.json")
    data, _ = load_dataset(tmp_path / "d.json")
    np.testing.assert_allclose(data.observations.q, measured.q, atol=1e-12)
    np.testing.assert_allclose(data.observations.centres_S, measured.centres_S, atol=1e-12)
    assert data.T_B_E is not None
    np.testing.assert_allclose(data.T_B_E, measured.T_B_E, atol=1e-9)
    code, out, err = run_cli("calibrate", tmp_path / "d.json", "-o", tmp_path / "r.json", "--json")
    assert code == 0, err
    assert json.loads(out)["fit_check"]["verdict"] == "go" and "controller" not in err
    doc = load_document(tmp_path / "r.json", CalibrationResultDocument)
    assert doc.fit_check is not None and doc.fit_check.verdict == "go"
    assert doc.fit_check.p_value is not None and doc.fit_check.p_value > 1e-3
    assert run_cli("report", tmp_path / "r.json", "-o", tmp_path / "r.html")[0] == 0
    assert 'data-fit-check="go"' in (tmp_path / "r.html").read_text()


@pytest.mark.parametrize("flange", ["fanuc", "abb", "quaternion"])
def test_every_flange_convention_gives_the_controller_pose(
    measured: Measured, tmp_path: Path, flange: str
) -> None:
    csv = write_csv(tmp_path / "m.csv", measured, flange=flange)
    code, _, err = _import(csv, tmp_path / "d.json")
    assert code == 0, err
    data, _ = load_dataset(tmp_path / "d.json")
    assert data.T_B_E is not None
    np.testing.assert_allclose(data.T_B_E, measured.T_B_E, atol=1e-9)


def test_json_summary_and_tsv(measured: Measured, tmp_path: Path) -> None:
    tsv = write_csv(tmp_path / "m.tsv", measured, length="m", suffix=True, delimiter="\t")
    code, out, err = _import(tsv, tmp_path / "d.json", "--json", "--diameter", "50")
    assert code == 0, err
    summary = json.loads(out)
    assert summary["poses"] == POSES and summary["sphere_diameter_mm"] == 50
    x = next(c for c in summary["columns"] if c["column"] == "x_m")
    assert x["unit"] == "m" and x["max"] == pytest.approx(measured.centres_S[:, 0].max() / 1000)
    data, _ = load_dataset(tmp_path / "d.json")
    np.testing.assert_allclose(data.observations.centres_S, measured.centres_S, atol=1e-9)


def test_degrees_given_as_radians_refused(measured: Measured, tmp_path: Path) -> None:
    csv = write_csv(tmp_path / "m.csv", measured, angle="deg")
    before = tree(tmp_path)
    code, _, err = _import(csv, tmp_path / "d.json")
    assert code == 2
    assert "observation 'obs00' (line 2), q1" in err and "look like degrees given as radians" in err
    assert "--angle-unit deg" in err and "_deg header suffix" in err
    assert tree(tmp_path) == before


def test_degrees_in_a_dataset_file_refused_by_calibrate(measured: Measured, tmp_path: Path) -> None:
    csv = write_csv(tmp_path / "m.csv", measured)
    assert _import(csv, tmp_path / "d.json")[0] == 0
    doc = json.loads((tmp_path / "d.json").read_text())
    for o in doc["observations"]:
        o["q"] = [math.degrees(v) for v in o["q"]]
    (tmp_path / "d.json").write_text(json.dumps(doc))
    before = tree(tmp_path)
    code, _, err = run_cli("calibrate", tmp_path / "d.json", "-o", tmp_path / "r.json")
    assert code == 2
    assert "d.json" in err and "degrees given as radians" in err and "× π/180" in err
    assert tree(tmp_path) == before


def test_metres_given_as_mm_refused(measured: Measured, tmp_path: Path) -> None:
    csv = write_csv(tmp_path / "m.csv", measured, length="m")
    before = tree(tmp_path)
    code, _, err = _import(csv, tmp_path / "d.json")
    assert code == 2
    assert "centres look like metres given as mm" in err and "--length-unit m" in err
    assert tree(tmp_path) == before


def test_out_of_limit_reading_refused(measured: Measured, tmp_path: Path) -> None:
    q = measured.q.copy()
    q5_max = robot_rows()[4]["q_max_rad"]
    q[7, 4] = q5_max + 0.05
    csv = write_csv(tmp_path / "m.csv", Measured(q, measured.T_B_E, measured.centres_S))
    before = tree(tmp_path)
    code, _, err = _import(csv, tmp_path / "d.json")
    assert code == 2
    assert f"observation 'obs07' (line 9), q5: reading {q5_max + 0.05:.6g} rad is outside" in err
    assert "1 of 60 observations" in err and "degrees" not in err.split("fix:")[0]
    assert tree(tmp_path) == before


@pytest.mark.parametrize(
    ("edit", "flag", "message"),
    [
        (lambda h: h.replace("q1,", "q1_deg,"), "--angle-unit=rad", "column 'q1_deg': the header says deg"),
        (
            lambda h: h.replace("q1,", "q1_mm,"),
            None,
            "column 'q1_mm': unit suffix _mm on a column that is an angle",
        ),
        (lambda h: h.replace("q6,", "q7,"), None, "joint columns q[1, 2, 3, 4, 5, 7]"),
        (lambda h: h.replace(",z", ",zz"), None, "missing column 'z'"),
        (lambda h: h.replace(",x,", ",x_m,"), "--length-unit=mm", "column 'x_m': the header says m"),
        (lambda h: h.replace("q5,", "j5,"), None, "joint columns of several families (j1.., q1..)"),
        (lambda h: h.replace("q1,", "Q1,").replace(",y,", ",Y,"), None, None),
    ],
)
def test_header_refusals_name_the_column(
    measured: Measured, tmp_path: Path, edit: object, flag: str | None, message: str | None
) -> None:
    csv = write_csv(tmp_path / "m.csv", measured)
    lines = csv.read_text().splitlines()
    csv.write_text("\n".join([edit(lines[0]), *lines[1:]]) + "\n")  # type: ignore[operator]
    code, _, err = _import(csv, tmp_path / "d.json", *([flag] if flag else []))
    if message is None:  # headers are case-insensitive
        assert code == 0, err
        return
    assert code == 2 and message in err, err
    assert not (tmp_path / "d.json").exists()


def test_bad_value_names_line_and_column(measured: Measured, tmp_path: Path) -> None:
    csv = write_csv(tmp_path / "m.csv", measured)
    lines = csv.read_text().splitlines()
    fields = lines[4].split(",")
    fields[8] = "n/a"
    lines[4] = ",".join(fields)
    csv.write_text("\n".join(lines) + "\n")
    code, _, err = _import(csv, tmp_path / "d.json")
    assert code == 2 and "line 5, column 'y': not a number ('n/a')" in err


def test_row_refusals_name_line_and_column(measured: Measured, tmp_path: Path) -> None:
    csv = write_csv(tmp_path / "m.csv", measured, flange="quaternion")
    lines = csv.read_text().splitlines()
    second = lines[3].split(",")
    second[0] = lines[2].split(",")[0]
    fields = lines[6].split(",")
    fields[-1] = "0.5"
    for edited, message in (
        ([*lines[:3], ",".join(second), *lines[4:]], "line 4, column 'id': 'obs01' is used on line 3 too"),
        (
            [*lines[:6], ",".join(fields), *lines[7:]],
            "line 7, columns flange_qx, flange_qy, flange_qz, flange_qw",
        ),
        ([*lines[:5], lines[5] + ",1", *lines[6:]], "line 6: 18 fields, the header has 17"),
    ):
        csv.write_text("\n".join(edited) + "\n")
        code, _, err = _import(csv, tmp_path / "d.json")
        assert code == 2 and message in err, err
        assert not (tmp_path / "d.json").exists()


def test_five_row_model_of_a_six_axis_robot_is_no_go(measured: Measured, tmp_path: Path) -> None:
    """The last reading dropped and a five-row model: the fit converges to ~20 mm and is refused."""
    robot = json.loads(ROBOT_FILE.read_text())
    robot["name"], robot["rows"] = "irb6650s-five-rows", robot["rows"][:5]
    (tmp_path / "five.json").write_text(json.dumps(robot))
    csv = write_csv(tmp_path / "m.csv", Measured(measured.q[:, :5], measured.T_B_E, measured.centres_S))
    code, _, err = run_cli(
        "dataset", "import", csv, "--robot", tmp_path / "five.json", "-o", tmp_path / "d.json"
    )
    assert code == 0, err
    before = tree(tmp_path)
    code, out, err = run_cli("calibrate", tmp_path / "d.json", "-o", tmp_path / "r.json", "--json")
    refused = json.loads(out)
    assert code == 3 and refused["converged"] and refused["output"] is None
    assert [r["name"] for r in refused["fit_check"]["reasons"]] == ["chi2-inconsistent"]
    assert "NO-GO chi2-inconsistent" in err and "larger than the noise allows" in err
    assert "nothing written" in err and tree(tmp_path) == before
    # Written on request, the verdict goes with it; the store will not activate it unforced.
    code, out, err = run_cli("calibrate", tmp_path / "d.json", "-o", tmp_path / "r.json", "--accept-warnings")
    assert code == 0, err
    assert "fit check    NO-GO (written by --accept-warnings)" in out
    doc = load_document(tmp_path / "r.json", CalibrationResultDocument)
    assert doc.fit_check is not None and doc.fit_check.verdict == "no-go" and doc.fit_check.accepted_warnings
    assert [r.name for r in doc.fit_check.reasons] == ["chi2-inconsistent"]
    code, _, err = run_cli("report", tmp_path / "r.json", "-o", tmp_path / "r.html")
    assert code == 0, err
    html = (tmp_path / "r.html").read_text()
    assert 'data-verdict="fit-no-go"' in html and 'data-fit-check="no-go"' in html
    assert "written by --accept-warnings" in html and "larger than the noise allows" in html
    store = tmp_path / "store"
    assert run_cli("store", "add", tmp_path / "r.json", "--store", store)[0] == 0
    code, _, err = run_cli("store", "activate", "1", "--store", store)
    assert code == 2 and "its fit is a NO-GO" in err and "chi2-inconsistent" in err
    code, _, err = run_cli("store", "activate", "1", "--store", store, "--force")
    assert code == 0 and "--force" in err


def test_not_converged_is_no_go(measured: Measured, tmp_path: Path) -> None:
    csv = write_csv(tmp_path / "m.csv", measured)
    assert _import(csv, tmp_path / "d.json")[0] == 0
    before = tree(tmp_path)
    code, _, err = run_cli(
        "calibrate", tmp_path / "d.json", "-o", tmp_path / "r.json", "--max-iterations", "1"
    )
    assert code == 3
    # One Levenberg–Marquardt step per solve (the outlier test's rounds each count theirs).
    assert "NO-GO not-converged: the fit did not converge: stopped after " in err
    assert "iterations without meeting the tolerance" in err
    assert tree(tmp_path) == before


def test_noise_ten_times_the_expected_is_no_go(tmp_path: Path) -> None:
    csv = write_csv(tmp_path / "m.csv", measure(POSES, seed=12, noise_scale=10.0))
    assert _import(csv, tmp_path / "d.json")[0] == 0
    before = tree(tmp_path)
    code, out, err = run_cli("calibrate", tmp_path / "d.json", "-o", tmp_path / "r.json", "--json")
    assert code == 3
    assert "NO-GO chi2-inconsistent" in err and "against σ 0.03393 mm per axis expected" in err
    check = json.loads(out)["fit_check"]
    assert 8 < math.sqrt(check["chi2"] / check["dof"]) < 12  # the residuals' RMS × the noise
    assert check["noise"].startswith("σ 0.03393 mm per axis expected")
    assert tree(tmp_path) == before
    # Declared with the right σ (the expected noise, ×10), the same data is consistent.
    code, out, err = run_cli(
        "calibrate",
        tmp_path / "d.json",
        "-o",
        tmp_path / "r.json",
        "--centre-sigma",
        "0.15",
        "--repeatability",
        "1.1",
        "--json",
    )
    assert code == 0 and json.loads(out)["fit_check"]["verdict"] == "go", err


def test_declared_sigma_ten_times_too_small_is_no_go(tmp_path: Path) -> None:
    """The noise per row in a sigma column: the data is noisier than it declares."""
    m = measure(POSES, seed=13, noise_scale=10.0)
    csv = write_csv(tmp_path / "m.csv", m, sigma=math.hypot(0.015, 0.11 / 3.615))
    code, _, err = _import(csv, tmp_path / "d.json")
    assert code == 0 and "centre covariance: sigma" in err
    code, _, err = run_cli("calibrate", tmp_path / "d.json", "-o", tmp_path / "r.json")
    assert code == 3 and "NO-GO chi2-inconsistent" in err
    assert not (tmp_path / "r.json").exists()
