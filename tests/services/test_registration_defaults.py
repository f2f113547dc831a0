"""One set of registration defaults: the CLI, the bus (path transformer, which the gateway's REST
jobs go through) and the API all take libcal's ``RegistrationSettings`` — the same scan gets the
same verdict everywhere."""

from __future__ import annotations

import inspect

from libcal.registration import RegistrationSettings
from services.cli._blade_register import register_command
from services.path_transformer.settings import PathTransformerSettings


def test_cli_bus_and_api_share_the_registration_defaults() -> None:
    api = RegistrationSettings()
    cli = inspect.signature(register_command).parameters["inlier_distance"].default
    assert cli == api.inlier_distance == 0.3
    bus = PathTransformerSettings().registration()
    # threads change the time, never the verdict; everything else is libcal's
    assert bus == RegistrationSettings(num_threads=bus.num_threads)
