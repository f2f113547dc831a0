"""The robots and calibration methods the cell knows: the one place each is registered.

Robots
    A built-in robot is a robot file in ``libcal/robots/`` (its ``name`` field is its name:
    :func:`libcal.robots.available_robots`); :data:`DEFAULT_ROBOT` is every command's and
    service's default. ``--robot`` also takes any robot file by path.
Methods
    The names are the one ``Literal`` :data:`~schemas.calibration.CalibrationMethod` (the result
    document's enum in the JSON Schema, the ``--method`` choices of the CLI, :data:`METHODS`);
    :func:`method_info` maps each name to its estimator, and mypy checks (``assert_never``) that
    every name has one. Adding a method: its name in that ``Literal``, its case here.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Final, assert_never, get_args

from libcal import CellModel
from libcal.identification import CalibrationResult, Observations, calibrate_paper, calibrate_reference6
from libcal.robots import SEED_ROBOT, available_robots
from schemas.calibration import CalibrationMethod

#: What ``--robot`` accepts, in words, for help texts and messages.
ROBOT_HELP = (
    f"Built-in robot ({', '.join(available_robots())}) or a robot file (JSON, the layout of "
    "libcal/robots/*.json)."
)


#: The default robot of every command and service (the seed paper's ABB IRB 6650S).
DEFAULT_ROBOT: Final = SEED_ROBOT
#: Every calibration method, in the order the CLI lists and ``grindcell compare`` runs them.
METHODS: tuple[CalibrationMethod, ...] = get_args(CalibrationMethod)
#: The method of ``grindcell calibrate`` and of the solver's jobs.
DEFAULT_METHOD: CalibrationMethod = "identified"

#: A one-step estimator: observations and the prior cell in, a result out.
OneStep = Callable[[Observations, CellModel], CalibrationResult]


@dataclass(frozen=True)
class MethodInfo:
    """A calibration method.

    Attributes
    ----------
    name : its name in files and on the command line.
    summary : one line for help texts.
    one_step : the estimator of a one-step method, or None for ``identified`` (iterated, with
        the options robust loss, fixed parameters, outlier rejection and iteration limit:
        :func:`services.workflows.calibrate.calibrate`).
    """

    name: CalibrationMethod
    summary: str
    one_step: OneStep | None


def method_info(name: CalibrationMethod) -> MethodInfo:
    """The registered method ``name``."""
    match name:
        case "identified":
            return MethodInfo(name, "every identifiable parameter, Levenberg–Marquardt from the prior", None)
        case "paper":
            return MethodInfo(
                name, "the seed paper's one step on pairs of unlike orientation", calibrate_paper
            )
        case "reference-6":
            return MethodInfo(name, "T_S_B and c_E only, from equal-orientation pairs", calibrate_reference6)
        case _:
            assert_never(name)


def robot_names() -> list[str]:
    """The built-in robots' names."""
    return available_robots()


def methods_help() -> str:
    """``name: summary`` of every method, for the CLI's ``--method`` help."""
    return "; ".join(f"{m}: {method_info(m).summary}" for m in METHODS)
