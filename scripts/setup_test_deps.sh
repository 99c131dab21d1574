#!/usr/bin/env bash
# System packages the host test tier needs (idempotent; fast when all are present):
#   can-utils  log2asc/asc2log and friends for the log-format tests
#   iproute2   ip netns for the udp-netns bus
#   chromium   headless browser that checks the HTML reports render
set -euo pipefail
pkgs=(can-utils iproute2 chromium)
missing=()
for p in "${pkgs[@]}"; do
    if ! dpkg-query -W -f='${Status}\n' "$p" 2>/dev/null | grep -q '^install ok installed$'; then
        missing+=("$p")
    fi
done
if ((${#missing[@]})); then
    sudo=()
    if [ "$(id -u)" -ne 0 ]; then sudo=(sudo); fi
    echo "apt-get install ${missing[*]}"
    "${sudo[@]}" apt-get update -qq
    "${sudo[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
        "${missing[@]}" >/dev/null
fi
