#!/usr/bin/env bash
# Install what the VM tier (scripts/vm/run.py) needs; idempotent and fast when all is present.
#
#   apt:  qemu-system-x86 (TCG emulation), linux-image-amd64 (a kernel with the vcan module),
#         can-utils (candump/cansend in the guest; log2asc/asc2log also work on the host),
#         kmod (modprobe) and iproute2 (ip link) used by the guest script,
#         busybox-static (virtme-ng needs it only when it must build an initramfs).
#   pip:  virtme-ng, pinned, into <repo>/.venv-vm (nothing is added to pyproject.toml).
#
# The guest runs the host's own root file system, so the project venv (<repo>/.venv, made by
# scripts/setup.sh) is what the guest's Python uses: run scripts/setup.sh too.
set -euo pipefail
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
VIRTME_NG_VERSION=1.42
PY=${PYTHON:-python3}
pkgs=(qemu-system-x86 linux-image-amd64 can-utils kmod iproute2 busybox-static)

missing=()
for p in "${pkgs[@]}"; do
    if ! dpkg-query -W -f='${Status}\n' "$p" 2>/dev/null | grep -q '^install ok installed$'; then
        missing+=("$p")
    fi
done
if ((${#missing[@]})); then
    sudo=()
    if [ "$(id -u)" -ne 0 ]; then sudo=(sudo); fi
    echo "vm setup: apt-get install ${missing[*]}"
    "${sudo[@]}" apt-get update -qq
    # INITRD=No: the kernel's postinst skips building an initramfs; virtme-ng boots without one.
    "${sudo[@]}" env DEBIAN_FRONTEND=noninteractive INITRD=No \
        apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

venv=$repo/.venv-vm
if ! "$venv/bin/vng" --version 2>/dev/null | grep -qx "virtme-ng $VIRTME_NG_VERSION"; then
    echo "vm setup: virtme-ng $VIRTME_NG_VERSION into $venv"
    [ -x "$venv/bin/python" ] || "$PY" -m venv "$venv"
    "$venv/bin/python" -m pip install -q "virtme-ng==$VIRTME_NG_VERSION"
fi

kernel=$(ls -1 /boot/vmlinuz-* 2>/dev/null | sort -V | tail -n 1 || true)
if [ -z "$kernel" ]; then
    echo "vm setup: no /boot/vmlinuz-* after installing linux-image-amd64" >&2
    exit 1
fi
if [ ! -x "$repo/.venv/bin/python" ]; then
    echo "vm setup: note: $repo/.venv is missing; run scripts/setup.sh for Python in the guest"
fi
echo "vm setup: ready ($(basename "$kernel"), $("$venv/bin/vng" --version))"
