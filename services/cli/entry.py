"""The root of the ``grindcell`` command: every command by name, imported only when it runs.

``grindcell --version`` and ``grindcell --help`` import typer and this module alone; ``grindcell
calibrate`` imports what calibrating needs and not open3d, FastAPI, SQLAlchemy, Zenoh or the
blade stack (``tests/test_startup_imports.py`` holds that).

To add a command: write it in its own module ``services/cli/_<topic>.py`` (a function with typer
options in its signature, or a ``typer.Typer`` of subcommands) and add one line to ``COMMANDS``
below — ``"name": Lazy("services.cli._<topic>:<attribute>", "<first line of its help>")``. Never
import a command module here or in ``services/cli/main.py``; a test checks the help line against
the command's docstring.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version
from typing import Annotated

import typer

from services.cli._lazy import Lazy, LazyGroup

_MAIN = "services.cli.main"

#: Every command of ``grindcell``, in the order ``--help`` lists them.
COMMANDS: dict[str, Lazy] = {
    "simulate": Lazy(
        f"{_MAIN}:simulate_command",
        "Simulate a calibration run: a dataset, its ground truth, and optionally held-out poses.",
    ),
    "calibrate": Lazy(
        "services.cli._calibrate:calibrate_command", "Calibrate a dataset and write the result file."
    ),
    "evaluate": Lazy(
        f"{_MAIN}:evaluate_command",
        "Held-out figures (mean, RMS, p95, max, mm) of a result on a dataset's poses.",
    ),
    "compare": Lazy(
        f"{_MAIN}:compare_command",
        "The three methods side by side on one simulated cell, against held-out true centres.",
    ),
    "demo": Lazy(
        f"{_MAIN}:demo_command",
        "Simulate → calibrate → evaluate, end to end (noisy, physical poses): by default on the seed "
        "paper's cell; any robot (built-in or a file) in its set-up.",
    ),
    "plan": Lazy(
        "services.cli._planning:plan_command",
        "Plan calibration poses: observable, visible, collision-free, in a short tour.",
    ),
    "check-poses": Lazy(
        "services.cli._planning:check_poses_command",
        "Predict each parameter's σ from a pose set before measuring; warn of those too loose.",
    ),
    "verify": Lazy(
        "services.cli._verification:verify_command",
        "k-fold (and hold-out) figures and the go/no-go verdict of a calibration.",
    ),
    "recheck": Lazy(
        "services.cli._verification:recheck_command",
        "Does a stored calibration still explain fresh scans? A χ² test with its p-value.",
    ),
    "export": Lazy("services.cli._export:export_command", "Export the calibrated model of a result."),
    "ros-overlay": Lazy(
        "services.cli._export:ros_overlay_command",
        "A calibration overlay for a ROS support package: each joint's calibrated origin (YAML) and a "
        "xacro macro writing the package's joints from it (docs/ros.md). Exit code 2 when the package's "
        "joints are not the calibration's prior robot (the joint named).",
    ),
    "correct": Lazy(
        "services.cli._export:correct_command",
        "Corrected targets: joints that reach desired flange poses on the calibrated robot.",
    ),
    "report": Lazy(
        "services.cli._gateway:report_command",
        "Write the calibration report of RESULT: one self-contained HTML page that prints on A4, and "
        "with --pdf the PDF of it.",
    ),
    "gateway": Lazy(
        "services.cli._gateway:gateway_command",
        "Serve the MES gateway (settings from GRINDCELL_* environment variables, e.g. "
        "GRINDCELL_GATEWAY_PORT, GRINDCELL_GATEWAY_DATA_DIR, GRINDCELL_GATEWAY_DATABASE_URL).",
    ),
    "cell-demo": Lazy(
        "services.cli._gateway:cell_demo_command",
        "The whole simulated cell as an MES drives it: start every process and the gateway, run a "
        "calibration job and a blade registration through REST, print the figures, stop everything.",
    ),
    "blade": Lazy(
        "services.cli._blade:blade_command",
        "Generate a parametric turbine blade (mesh in {W}, mm) and its raster grinding path.",
    ),
    "scan-blade": Lazy(
        "services.cli._blade:scan_blade_command",
        "Simulate a scan of the blade clamped on the flange with a random error, at views of both sides.",
    ),
    "register": Lazy(
        "services.cli._blade_register:register_command",
        "Register a blade scan to its CAD model on a calibration: the clamping T_E_W and how far to "
        "trust it.",
    ),
    "check-views": Lazy(
        "services.cli._blade_path:check_views_command",
        "Check views of a grinding path: postures of its waypoints, backed off the belt, to scan the "
        "blade at.",
    ),
    "path": Lazy(
        "services.cli._blade_path:path_command",
        "Joint targets of a grinding path on the calibrated robot (seed eq. 1: T_T_W = T_T_B · T_B_E "
        "· T_E_W).",
    ),
    "store": Lazy(
        "services.cli._store:store_app",
        "The calibration lifecycle store: immutable versions per cell, one active.",
    ),
    "cell": Lazy(
        "services.cli._cell:cell_app",
        "Run the cell's processes on loopback behind an authenticating router with access control.",
    ),
    "robot": Lazy(
        "services.cli._robot:robot_app",
        "Robot models: from a vendor's DH table or a URDF; validate, show, list.",
    ),
    "setup": Lazy(
        "services.cli._setup:setup_app",
        "Cell set-ups: where the scanner and the sphere are, what the scanner sees, what is in the way.",
    ),
    "dataset": Lazy(
        "services.cli._dataset:dataset_app",
        "Calibration datasets from what a user has: a CSV/TSV of joint readings and centres.",
    ),
}


class _Root(LazyGroup):
    lazy = COMMANDS


app = typer.Typer(
    name="grindcell",
    cls=_Root,
    help="Hand-eye and kinematic calibration of a scanner and a robot from sphere scans.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


def package_version() -> str:
    """The installed grindcell's version (libcal's ``__version__`` when run from a source tree)."""
    try:
        return version("grindcell")
    except PackageNotFoundError:
        import libcal

        return libcal.__version__


def _version(value: bool) -> None:
    if value:
        typer.echo(f"grindcell {package_version()}")
        raise typer.Exit()


@app.callback()
def _root(
    version: Annotated[
        bool,
        typer.Option("--version", callback=_version, is_eager=True, help="Print the version."),
    ] = False,
) -> None:
    """Hand-eye and kinematic calibration of a scanner and a robot from sphere scans."""


def main() -> None:
    """Entry point of the ``grindcell`` console script."""
    app(prog_name="grindcell")


if __name__ == "__main__":
    main()
