#!/usr/bin/env bash
# Installs what grindcell needs on a fresh Debian machine: open3d's system libraries, Chromium (the
# report test), then the package itself with its test tools.
set -euo pipefail
PYTHON=${PYTHON:-python3}
if command -v apt-get >/dev/null 2>&1 && ! ldconfig -p | grep -q libusb-1.0.so.0; then
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libusb-1.0-0 libgomp1 >/dev/null
fi
# Headless Chromium renders the calibration report in the tests.
if command -v apt-get >/dev/null 2>&1 && ! command -v chromium >/dev/null 2>&1; then
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null
fi
"$PYTHON" -m pip install -q --disable-pip-version-check -e '.[dev]'
