"""Private network namespaces for the ``udp-netns`` bus, and ``vcan`` set-up.

python-can's ``udp_multicast`` interface sends real IP multicast.  On a machine's real
interface those packets would leave the machine, so hilbench only ever opens it inside a
private network namespace whose only interface is ``lo``, with the IPv4 multicast route on
``lo`` (the recipe of :func:`private_netns`; it needs root).  Every process of the bench then
runs under ``ip netns exec NAME ...`` (:func:`netns_exec_prefix`).
"""

from __future__ import annotations

import os
import re
import secrets
import shutil
import socket
import subprocess
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import NamedTuple

from hilbench.errors import BusError

__all__ = [
    "MULTICAST_ROUTE",
    "Isolation",
    "VcanResult",
    "list_netns",
    "net_interfaces",
    "netns_available",
    "netns_exec_prefix",
    "netns_isolation",
    "private_netns",
    "vcan_up",
]

MULTICAST_ROUTE = "224.0.0.0/4"
_NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,31}$")
_TIMEOUT_S = 20.0


class Isolation(NamedTuple):
    """Whether this process's network namespace has no interface but ``lo``, and why."""

    private: bool
    reason: str


class VcanResult(NamedTuple):
    """Outcome of :func:`vcan_up`: ``ok`` and a one-line reason."""

    ok: bool
    reason: str


def _ip_binary() -> str:
    ip = shutil.which("ip")
    if ip is None:
        raise BusError("iproute2's 'ip' command is not installed")
    return ip


def _ip(*args: str) -> subprocess.CompletedProcess[str]:
    try:
        return subprocess.run(
            [_ip_binary(), *args], capture_output=True, text=True, timeout=_TIMEOUT_S, check=False
        )
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise BusError(f"ip {' '.join(args)}: {exc}") from exc


def _ip_ok(*args: str) -> None:
    r = _ip(*args)
    if r.returncode != 0:
        why = (r.stderr or r.stdout).strip() or f"exit status {r.returncode}"
        raise BusError(f"ip {' '.join(args)} failed: {why}")


def net_interfaces() -> set[str]:
    """Interfaces visible to this process: ``if_nameindex()`` and ``/sys/class/net`` merged.

    ``if_nameindex`` asks the kernel about the current network namespace; ``/sys/class/net``
    shows the namespace sysfs was mounted for (``ip netns exec`` remounts it).  The union is
    the conservative answer.
    """
    names = {name for _, name in socket.if_nameindex()}
    sys_net = Path("/sys/class/net")
    if sys_net.is_dir():
        names.update(p.name for p in sys_net.iterdir())
    return names


def netns_isolation() -> Isolation:
    """Is this process in a network namespace whose only interface is ``lo``?"""
    others = sorted(net_interfaces() - {"lo"})
    if others:
        return Isolation(
            False,
            f"this network namespace has interfaces other than lo ({', '.join(others)}): "
            "multicast packets could leave the machine",
        )
    return Isolation(True, "the only network interface is lo")


def netns_available() -> tuple[bool, str]:
    """Can this process create network namespaces (``ip`` present, root, ``ip netns`` works)?"""
    if shutil.which("ip") is None:
        return False, "iproute2's 'ip' command is not installed"
    if os.geteuid() != 0:
        return False, "creating a network namespace needs root"
    r = _ip("netns", "list")
    if r.returncode != 0:
        return False, f"'ip netns list' failed: {(r.stderr or r.stdout).strip()}"
    return True, "ip netns is available"


def list_netns() -> list[str]:
    """Names of the named network namespaces (``ip netns list``)."""
    r = _ip("netns", "list")
    if r.returncode != 0:
        raise BusError(f"ip netns list failed: {(r.stderr or r.stdout).strip()}")
    return [line.split()[0] for line in r.stdout.splitlines() if line.strip()]


def netns_exec_prefix(name: str) -> list[str]:
    """The argv prefix that runs a command inside namespace ``name``."""
    _check_name(name)
    return [_ip_binary(), "netns", "exec", name]


def _check_name(name: str) -> None:
    if not _NAME_RE.match(name):
        raise BusError(
            f"invalid network namespace name {name!r}: expected 1-32 of [A-Za-z0-9_.-], "
            "starting with a letter or digit"
        )


@contextmanager
def private_netns(name: str | None = None) -> Iterator[str]:
    """Create a private network namespace for the ``udp-netns`` bus; delete it on exit.

    Recipe: ``ip netns add NAME; ip -n NAME link set lo up; ip -n NAME link set lo multicast
    on; ip -n NAME route add 224.0.0.0/4 dev lo``.  Yields the name.  The namespace is
    deleted however the block exits; an existing namespace of that name is never touched.
    """
    if name is None:
        name = f"hilbench-{os.getpid()}-{secrets.token_hex(3)}"
    _check_name(name)
    if name in list_netns():
        raise BusError(f"network namespace {name!r} already exists; refusing to reuse it")
    _ip_ok("netns", "add", name)
    body_done = False
    try:
        _ip_ok("-n", name, "link", "set", "lo", "up")
        _ip_ok("-n", name, "link", "set", "lo", "multicast", "on")
        _ip_ok("-n", name, "route", "add", MULTICAST_ROUTE, "dev", "lo")
        yield name
        body_done = True
    finally:
        r = _ip("netns", "delete", name)
        if r.returncode != 0 and body_done:
            raise BusError(f"could not delete network namespace {name!r}: {r.stderr.strip()}")


def vcan_up(channel: str = "vcan0", *, fd: bool = True) -> VcanResult:
    """Create (if needed) and bring up virtual CAN interface ``channel``.

    Runs ``ip link add dev CHANNEL type vcan``, then (for CAN FD frames) ``ip link set CHANNEL
    mtu 72`` and ``ip link set CHANNEL up``.  Never raises for a refusal: returns
    ``VcanResult(False, reason)`` naming what the kernel or the system said.
    """
    if shutil.which("ip") is None:
        return VcanResult(False, "iproute2's 'ip' command is not installed")
    exists = _ip("link", "show", "dev", channel).returncode == 0
    if not exists:
        if os.geteuid() != 0:
            return VcanResult(False, f"{channel} does not exist and creating it needs root")
        r = _ip("link", "add", "dev", channel, "type", "vcan")
        if r.returncode != 0:
            why = (r.stderr or r.stdout).strip()
            return VcanResult(
                False,
                f"the kernel refused to create {channel} ({why}): no vcan support in this "
                "kernel (try 'modprobe vcan', or use the VM tier)",
            )
    steps = ([["link", "set", channel, "mtu", "72"]] if fd else []) + [
        ["link", "set", channel, "up"]
    ]
    for args in steps:
        r = _ip(*args)
        if r.returncode != 0:
            return VcanResult(False, f"ip {' '.join(args)} failed: {r.stderr.strip()}")
    return VcanResult(True, f"{channel} is up" + (" (CAN FD, mtu 72)" if fd else ""))
