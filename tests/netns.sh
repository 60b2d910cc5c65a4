#!/usr/bin/env bash
# Runs a command inside a private network namespace that has only a loopback
# interface, so nothing it sends can leave this machine:
#
#   bash tests/netns.sh cargo test -p hcas_ros -- --include-ignored
#
# Every DDS test and benchmark of hcas runs through this. Inside, `lo` is up with
# multicast on and the multicast range 224.0.0.0/4 routed to it, so RustDDS's SPDP
# multicast (239.255.0.1) works, including between a publisher and a subscriber of
# the same participant (which needs loopback multicast). There is no other
# interface and no default route: any other destination fails with "network is
# unreachable". The command sees HCAS_NETNS=1; a nested call runs the command
# directly in the namespace it is already in.
#
# Needs unshare (util-linux) and ip (iproute2). As root it uses a plain network
# namespace; otherwise it asks for a user namespace mapping the caller to root
# (unprivileged user namespaces must be enabled).
set -euo pipefail

if [ "$#" -eq 0 ]; then
    echo "usage: bash tests/netns.sh COMMAND [ARG...]" >&2
    exit 2
fi

if [ "${HCAS_NETNS:-}" = 1 ]; then
    exec "$@"
fi

for tool in unshare ip; do
    if ! command -v "$tool" >/dev/null 2>&1; then
        echo "tests/netns.sh: '$tool' is missing (install util-linux and iproute2)" >&2
        exit 2
    fi
done

if [ "$(id -u)" -eq 0 ]; then
    ns=(unshare --net)
else
    ns=(unshare --user --map-root-user --net)
fi

# The inner script gets the command as its positional parameters ("$@"), so every
# argument keeps its quoting.
exec "${ns[@]}" -- sh -c '
    set -e
    ip link set lo up
    ip link set lo multicast on
    ip route add 224.0.0.0/4 dev lo
    HCAS_NETNS=1
    export HCAS_NETNS
    exec "$@"
' tests/netns.sh "$@"
