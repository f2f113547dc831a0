#!/usr/bin/env bash
# Makes deploy/secrets/: a random password per bus identity (services/bus/acl.py), the router's
# username:password dictionary, and the gateway's first admin API key. Existing files are kept.
#   ./make-secrets.sh            one cell with its own router: identities are the roles
#   ./make-secrets.sh CELL_ID    one cell of several on a shared router (router_cells.py): the
#                                identities are CELL_ID.<role>; secrets/zenoh-users.txt holds this
#                                cell's lines only, to be appended to the shared router's dictionary
set -euo pipefail
cd "$(dirname "$0")"
umask 077
cell=${1:-}
if [ -n "$cell" ] && ! [[ "$cell" =~ ^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$ ]]; then
    echo "make-secrets: $cell is not a cell id (letters, digits, . _ -; 64 at most)" >&2
    exit 2
fi
prefix=${cell:+$cell.}
mkdir -p secrets
identities=(robot_adapter scanner_adapter calibration_solver path_transformer gateway operator)
for who in "${identities[@]}"; do
    [ -s "secrets/$who.password" ] || openssl rand -hex 24 > "secrets/$who.password"
done
: > secrets/zenoh-users.txt
for who in "${identities[@]}"; do
    printf '%s:%s\n' "$prefix$who" "$(cat "secrets/$who.password")" >> secrets/zenoh-users.txt
done
[ -s secrets/gateway_bootstrap_key ] || openssl rand -hex 32 > secrets/gateway_bootstrap_key
echo "secrets in $(pwd)/secrets (the operator's password is for 'grindcell cell' against the router)"
if [ -n "$cell" ]; then
    echo "identities ${prefix}<role>: append secrets/zenoh-users.txt to the shared router's dictionary"
fi
