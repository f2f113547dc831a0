#!/usr/bin/env bash
# Builds the grindcell image with podman (no Docker engine needed) and checks it without starting
# a container: `grindcell --version` and each service's --check-config run inside the image with
# `buildah run --isolation chroot`. Where the pinned Debian base cannot be pulled, it is made
# locally with debootstrap and imported under the name the Dockerfile's FROM uses.
#   deploy/build-image.sh [TAG]          (default localhost/grindcell:<version in pyproject.toml>)
# Needs podman, buildah and debootstrap (apt-get install -y podman buildah debootstrap) and root.
# Env: DEBIAN_MIRROR (debootstrap's mirror; its default otherwise), GRINDCELL_PULL_BASE=1 (try
# pulling the base first).
set -euo pipefail
cd "$(dirname "$0")/.."
for tool in podman buildah debootstrap; do
    command -v "$tool" >/dev/null || { echo "build-image: $tool is not installed" >&2; exit 1; }
done
VERSION=$(sed -n 's/^version = "\(.*\)"/\1/p' pyproject.toml | head -1)
TAG=${1:-localhost/grindcell:$VERSION}
BASE=$(sed -n 's/^ARG BASE_IMAGE=//p' deploy/Dockerfile)
SUITE=bookworm # Debian 12, the base's release
SERVICES=(robot_adapter scanner_adapter calibration_solver path_transformer gateway)
t0=$SECONDS

step() { echo "== build-image: $* ($((SECONDS - t0)) s)"; }

if ! podman image exists "$BASE"; then
    if [ "${GRINDCELL_PULL_BASE:-0}" = 1 ] && podman pull "$BASE"; then
        step "pulled $BASE"
    else
        step "making $BASE with debootstrap ($SUITE, minbase)"
        root=$(mktemp -d)
        trap 'rm -rf "$root"' EXIT
        debootstrap --variant=minbase "$SUITE" "$root" ${DEBIAN_MIRROR:+"$DEBIAN_MIRROR"} >/dev/null
        rm -rf "$root"/var/cache/apt/archives/*.deb "$root"/var/lib/apt/lists/*
        tar -C "$root" -c . | podman import --change 'CMD ["/bin/bash"]' - "$BASE" >/dev/null
        rm -rf "$root"
        trap - EXIT
    fi
fi
# The host's pip set-up (a CA bundle for a TLS-inspecting proxy, local wheel folders) is lent to
# the build: bind-mounted read-only and named by the Dockerfile's PIP_* build arguments.
host_pip() { python3 -m pip config get "global.$1" 2>/dev/null || true; }
build_opts=()
cert=${PIP_CERT:-$(host_pip cert)}
# (mounted aside: every RUN step sees the volumes, and the image's own CA bundle must stay writable)
lent_ca=/run/grindcell-build/ca.crt
if [ -n "$cert" ]; then build_opts+=(--volume "$cert:$lent_ca:ro" --build-arg "PIP_CERT=$lent_ca"); fi
links=${PIP_FIND_LINKS:-$(host_pip find-links)}
for dir in $links; do [ -d "$dir" ] && build_opts+=(--volume "$dir:$dir:ro"); done
if [ -n "$links" ]; then build_opts+=(--build-arg "PIP_FIND_LINKS=$links"); fi
extra=${PIP_EXTRA_INDEX_URL:-$(host_pip extra-index-url)}
for url in $extra; do
    dir=${url#file://}
    # A local simple index links to files beside it: lend its parent folder.
    if [ "$dir" != "$url" ] && [ -d "$dir" ]; then parent=$(dirname "$dir"); build_opts+=(--volume "$parent:$parent:ro"); fi
done
if [ -n "$extra" ]; then build_opts+=(--build-arg "PIP_EXTRA_INDEX_URL=$extra"); fi

step "building $TAG from $BASE"
# Docker format: the OCI format has no HEALTHCHECK.
podman build --isolation chroot --format docker "${build_opts[@]}" -f deploy/Dockerfile -t "$TAG" .

step "checking $TAG inside the image (buildah run, no container started)"
box=$(buildah from --pull=never "$TAG")
trap 'buildah rm "$box" >/dev/null' EXIT
run() { buildah run --isolation chroot --user grindcell "$@"; }
run "$box" -- grindcell --version
bus=(--env GRINDCELL_MODE=client --env 'GRINDCELL_CONNECT=["tcp/router:7447"]' --env GRINDCELL_LOG_FORMAT=json)
for service in "${SERVICES[@]}"; do
    run "${bus[@]}" "$box" -- python -m services.config "$service" >/dev/null
    echo "python -m services.config $service: ok"
done
for service in "${SERVICES[@]}"; do # each service's own main() answers the flag
    run "${bus[@]}" "$box" -- "grindcell-$service" --check-config >/dev/null
    echo "grindcell-$service --check-config: ok"
done
refused() { # VARIABLE=VALUE SERVICE: the service's check must refuse the value with exit code 2
    local rc=0
    run --env "$1" "$box" -- "grindcell-$2" --check-config >/dev/null 2>&1 || rc=$?
    if [ "$rc" -ne 2 ]; then
        echo "build-image: grindcell-$2 --check-config with $1 exited $rc, not 2" >&2
        exit 1
    fi
    echo "grindcell-$2 --check-config with $1: refused (exit 2)"
}
refused GRINDCELL_ROBOT_SPEED=-1 robot_adapter
refused GRINDCELL_GATEWAY_PORT=0 gateway
run "$box" -- python -c 'import psycopg; print("psycopg", psycopg.__version__, psycopg.pq.__impl__)'
step "done: $TAG ($(podman image inspect --format '{{.Size}}' "$TAG") bytes)"
