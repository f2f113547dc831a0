"""Robot-adapter settings (environment, prefix ``GRINDCELL_ROBOT_`` for its own fields)."""

from __future__ import annotations

from pathlib import Path

from pydantic import Field, NonNegativeFloat, PositiveFloat, SecretStr, model_validator
from pydantic_settings import SettingsConfigDict

from services.cell.simulated import SimulatedCellSettings


class RobotAdapterSettings(SimulatedCellSettings):
    """The bus, and which robot: ``GRINDCELL_ROBOT_URL`` ``simulated`` (default: the simulated
    robot ``GRINDCELL_ROBOT_MODEL`` — a built-in name or a robot file; default the seed paper's
    IRB6650S with Table II errors — in ``GRINDCELL_ROBOT_SETUP``) or an ABB controller
    ``abb-rws1://HOST:PORT`` (RobotWare 6) / ``abb-rws2://HOST:PORT`` (RobotWare 7, HTTPS), whose
    joint limits are the model's."""

    model_config = SettingsConfigDict(env_prefix="GRINDCELL_", extra="ignore", frozen=True)

    robot_url: str = Field(
        default="simulated", description="simulated, abb-rws1://HOST:PORT or abb-rws2://HOST:PORT."
    )
    robot_speed: PositiveFloat = Field(default=1.0, description="Default joint speed, rad/s.")
    robot_time_scale: NonNegativeFloat = Field(
        default=1.0, description="Factor on simulated motion time (0: instant)."
    )
    robot_repeatability: NonNegativeFloat = Field(default=0.11, description="ISO 9283 RP, mm.")
    robot_seed: int = Field(default=0, description="Seeds the repeatability scatter.")
    robot_rws_user: str = Field(default="Default User", description="The RWS user (see docs/abb.md).")
    robot_rws_password: SecretStr = Field(default=SecretStr("robotics"), description="Its password.")
    robot_rws_ca: Path | None = Field(
        default=None, description="RWS 2.0: the controller's certificate (PEM) to check TLS against."
    )
    robot_rws_insecure: bool = Field(
        default=False, description="RWS 2.0 without a certificate: accept any (not checked)."
    )
    robot_rws_timeout_s: PositiveFloat = Field(default=1.0, description="Deadline of each RWS request, s.")
    robot_move_timeout_s: PositiveFloat = Field(default=60.0, description="Deadline of a move, s.")
    robot_simulation_truth: bool = Field(
        default=False,
        description="Emulated controllers only: the simulated true flange pose (simulated scanner).",
    )
    robot_egm_target: str | None = Field(
        default=None,
        pattern=r"^[^:\s]+:\d{1,5}$",
        description=(
            "Simulated robot: HOST:PORT to stream its readings to as EGM (a controller streams its "
            "own); None: no stream."
        ),
    )
    robot_egm_rate: PositiveFloat = Field(default=250.0, description="Simulated robot: the EGM rate, Hz.")
    robot_egm_clock_offset_s: float = Field(
        default=0.0, description="Simulated robot: its EGM clock minus this host's, s."
    )

    @model_validator(mode="after")
    def _robot_url(self) -> RobotAdapterSettings:
        if self.robot_egm_target is not None and self.robot_url != "simulated":
            raise ValueError(
                "robot_egm_target: only the simulated robot streams EGM from the adapter; a "
                "controller streams its own (docs/abb.md)"
            )
        if self.robot_url == "simulated":
            return self
        from services.robot_adapter.abb.rws_connect import parse_robot_url

        where = parse_robot_url(self.robot_url)
        if where.dialect.scheme == "https" and self.robot_rws_ca is None and not self.robot_rws_insecure:
            raise ValueError(
                "robot_url: RWS 2.0 is HTTPS: set GRINDCELL_ROBOT_RWS_CA to the controller's certificate "
                "or GRINDCELL_ROBOT_RWS_INSECURE=true"
            )
        if self.robot_rws_ca is not None and not self.robot_rws_ca.is_file():
            raise ValueError(f"robot_rws_ca: {self.robot_rws_ca} is not a file")
        return self
