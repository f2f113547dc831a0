#!/usr/bin/env bash
# Makes deploy/secrets/: a random password per bus identity (services/bus/acl.py), the router's
# username:password dictionary, the gateway's first admin API key, and the gateway's HTTPS
# certificate (self-signed P-256, for localhost, 127.0.0.1 and the compose name "gateway", plus
# GATEWAY_TLS_SAN, e.g. GATEWAY_TLS_SAN=DNS:cell3.plant.example,IP:10.1.2.3; replace the two
# gateway-tls.* files by the plant CA's to make MES clients trust it). Existing files are kept.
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
if ! [ -s secrets/gateway-tls.crt ] || ! [ -s secrets/gateway-tls.key ]; then
    san="DNS:localhost,DNS:gateway,IP:127.0.0.1${GATEWAY_TLS_SAN:+,$GATEWAY_TLS_SAN}"
    openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -days 825 \
        -subj "/CN=${prefix}grindcell-gateway" -addext "subjectAltName=$san" \
        -keyout secrets/gateway-tls.key -out secrets/gateway-tls.crt 2> /dev/null
    echo "gateway certificate for $san: secrets/gateway-tls.crt (give it to the MES to trust)"
fi
echo "secrets in $(pwd)/secrets (the operator's password is for 'grindcell cell' against the router)"
if [ -n "$cell" ]; then
    echo "identities ${prefix}<role>: append secrets/zenoh-users.txt to the shared router's dictionary"
fi
