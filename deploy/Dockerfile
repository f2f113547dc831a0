# One image for every grindcell service; the command chooses the service (see compose.yaml):
#   grindcell-gateway | grindcell-robot_adapter | grindcell-scanner_adapter |
#   grindcell-calibration_solver | grindcell-path_transformer   (each takes --check-config)
# Build from the repository root:  podman build -f deploy/Dockerfile -t grindcell:0.1.0 .
# The base is Debian 12 slim, pinned; its Python 3.11 is the one the project targets. Where no
# registry can be reached, deploy/build-image.sh makes this base with debootstrap instead.
ARG BASE_IMAGE=docker.io/library/debian:12.8-slim

FROM ${BASE_IMAGE} AS build
ENV DEBIAN_FRONTEND=noninteractive PIP_NO_CACHE_DIR=1 PIP_DISABLE_PIP_VERSION_CHECK=1
RUN apt-get update \
 && apt-get install -y --no-install-recommends python3 python3-venv python3-pip ca-certificates \
 && rm -rf /var/lib/apt/lists/*
RUN python3 -m venv /opt/grindcell
# Optional: pip's CA bundle and local wheel folders (build-image.sh lends the host's, if any).
ARG PIP_CERT
ARG PIP_FIND_LINKS
ARG PIP_EXTRA_INDEX_URL
WORKDIR /src
COPY pyproject.toml ./
# The dependencies first, from pyproject.toml alone (empty packages and README stand in), so this
# layer — open3d alone is ~400 MB — is reused until the dependencies change. The postgres extra:
# psycopg 3 with its own libpq (psycopg-binary), for postgresql+psycopg:// URLs.
RUN mkdir libcal schemas services \
 && touch README.md libcal/__init__.py schemas/__init__.py services/__init__.py \
 && /opt/grindcell/bin/pip install '.[postgres]' \
 && /opt/grindcell/bin/pip uninstall -y grindcell \
 && rm -rf libcal schemas services build *.egg-info
COPY README.md ./
COPY libcal libcal
COPY schemas schemas
COPY services services
RUN /opt/grindcell/bin/pip install --no-deps .

FROM ${BASE_IMAGE}
ENV DEBIAN_FRONTEND=noninteractive
# open3d links libusb-1.0-0, libgomp1 and the GL dispatch libraries (libEGL, libGL) at import,
# even headless; tini forwards SIGTERM and reaps children.
RUN apt-get update \
 && apt-get install -y --no-install-recommends python3 libusb-1.0-0 libgomp1 libegl1 libgl1 \
    tini ca-certificates \
 && rm -rf /var/lib/apt/lists/*
RUN useradd --system --uid 10001 --user-group --home-dir /var/lib/grindcell --create-home grindcell
COPY --from=build /opt/grindcell /opt/grindcell
ENV PATH=/opt/grindcell/bin:$PATH \
    PYTHONUNBUFFERED=1 \
    PYTHONDONTWRITEBYTECODE=1 \
    GRINDCELL_LOG_FORMAT=json
USER grindcell
WORKDIR /var/lib/grindcell
VOLUME ["/var/lib/grindcell"]
HEALTHCHECK --interval=15s --timeout=5s --start-period=30s --retries=3 \
    CMD ["python", "-m", "services.healthcheck"]
ENTRYPOINT ["/usr/bin/tini", "--"]
CMD ["grindcell-gateway"]
