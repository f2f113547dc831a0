#!/usr/bin/env bash
# Makes deploy/secrets/: a random password per bus identity (services/bus/acl.py), the router's
# username:password dictionary, and the gateway's first admin API key. Existing files are kept.
set -euo pipefail
cd "$(dirname "$0")"
umask 077
mkdir -p secrets
identities=(robot_adapter scanner_adapter calibration_solver path_transformer gateway operator)
for who in "${identities[@]}"; do
    [ -s "secrets/$who.password" ] || openssl rand -hex 24 > "secrets/$who.password"
done
: > secrets/zenoh-users.txt
for who in "${identities[@]}"; do
    printf '%s:%s\n' "$who" "$(cat "secrets/$who.password")" >> secrets/zenoh-users.txt
done
[ -s secrets/gateway_bootstrap_key ] || openssl rand -hex 32 > secrets/gateway_bootstrap_key
echo "secrets in $(pwd)/secrets (the operator's password is for 'grindcell cell' against the router)"
