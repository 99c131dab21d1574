"""Open a bench bus by interface name: ``virtual``, ``socketcan`` or ``udp-netns``.

The same node code runs on every interface; only these ``can.Bus(...)`` arguments differ.
Every bus is opened CAN FD capable, because the two target-angle frames are CAN FD.

* ``virtual``: the in-process bus of :mod:`hilbench.bus.inproc` (python-can's ``BusABC`` API,
  like its ``VirtualBus`` but one copy per frame and filters applied at delivery); every bus
  object on the same ``channel`` name in one process sees the others' frames.
* ``socketcan``: the kernel's SocketCAN (``vcan0``); a failure to open names the interface,
  the channel and the OS reason.
* ``udp-netns``: python-can's ``udp_multicast`` (:mod:`hilbench.bus.udp`: same wire format,
  receive filters applied before a frame is built), refused unless this process is inside a
  network namespace whose only interface is ``lo`` (see :mod:`hilbench.bus.netns`).
"""

from __future__ import annotations

import errno
import ipaddress
import socket
import sys
import zlib
from typing import Any, NamedTuple

import can
from can.bus import CanProtocol

from hilbench.bus.inproc import InProcessBus
from hilbench.bus.netns import netns_isolation
from hilbench.bus.udp import FilteredUdpMulticastBus
from hilbench.errors import BusError

__all__ = [
    "INTERFACES",
    "SO_RCVBUFFORCE",
    "UDP_PORT",
    "DetectedInterface",
    "detect_default_interface",
    "enlarge_socket_rcvbuf",
    "open_bus",
    "udp_group_for",
]

INTERFACES = ("virtual", "socketcan", "udp-netns")
UDP_PORT = 43113  # python-can's udp_multicast default port

_OS_REASONS = {
    errno.EAFNOSUPPORT: "this kernel has no CAN support (AF_CAN unavailable)",
    errno.ENODEV: "no such network interface (create it: ip link add dev {ch} type vcan)",
    errno.ENXIO: "no such network interface (create it: ip link add dev {ch} type vcan)",
    errno.EPERM: "permission denied",
    errno.EACCES: "permission denied",
    errno.ENETDOWN: "the interface is down (ip link set {ch} up)",
}


class DetectedInterface(NamedTuple):
    """The interface :func:`detect_default_interface` chose, and a one-line reason."""

    interface: str
    reason: str


def udp_group_for(channel: str) -> str:
    """The IPv4 multicast group of a ``udp-netns`` channel.

    A channel that is an IPv4 multicast address is used as is; any other name (``vcan0``)
    maps deterministically into the organisation-local scope 239.192.0.0/16 (RFC 2365):
    ``239.192.<hi>.<lo>`` from the low 16 bits of the CRC-32 of the name.
    """
    try:
        addr = ipaddress.ip_address(channel)
    except ValueError:
        h = zlib.crc32(channel.encode()) & 0xFFFF
        return f"239.192.{h >> 8}.{h & 0xFF}"
    if addr.version != 4 or not addr.is_multicast:
        raise BusError(
            f"udp-netns channel {channel!r}: expected an IPv4 multicast group (224.0.0.0/4; "
            "the namespace routes only IPv4 multicast) or a channel name"
        )
    return str(addr)


def _os_errno(exc: BaseException) -> int | None:
    for e in (exc, exc.__cause__, exc.__context__):
        if isinstance(e, OSError) and e.errno is not None:
            return e.errno
        code = getattr(e, "error_code", None)
        if isinstance(code, int):
            return code
    return None


def _open_socketcan(channel: str, kwargs: dict[str, Any]) -> can.BusABC:
    kwargs.setdefault("fd", True)
    try:
        return can.Bus(interface="socketcan", channel=channel, **kwargs)
    except (OSError, can.CanError) as exc:
        code = _os_errno(exc)
        reason = _OS_REASONS.get(code, "").format(ch=channel) if code is not None else ""
        detail = f"{reason}; " if reason else ""
        raise BusError(
            f"cannot open interface socketcan, channel {channel}: {detail}{exc}"
        ) from exc


def _open_udp_netns(channel: str, kwargs: dict[str, Any]) -> can.BusABC:
    isolated = netns_isolation()
    if not isolated.private:
        raise BusError(
            f"refusing to open interface udp-netns, channel {channel}: {isolated.reason}. "
            "Run the process inside a private namespace (hilbench.bus.private_netns, "
            "ip netns exec NAME ...)"
        )
    group = udp_group_for(channel)
    kwargs.setdefault("port", UDP_PORT)
    kwargs.setdefault("fd", True)
    kwargs["hop_limit"] = 1
    try:
        bus = FilteredUdpMulticastBus(channel=group, **kwargs)
    except (OSError, can.CanError, RuntimeError) as exc:
        raise BusError(
            f"cannot open interface udp-netns, channel {channel} ({group}): {exc}"
        ) from exc
    _grow_receive_buffer(bus)
    return bus


SO_RCVBUFFORCE: int | None = getattr(
    socket, "SO_RCVBUFFORCE", 33 if sys.platform.startswith("linux") else None
)
"""Linux's SO_RCVBUFFORCE (33): Python's ``socket`` module does not export it (3.11)."""


def enlarge_socket_rcvbuf(sock: socket.socket, size: int) -> int:
    """Ask for a ``size``-byte receive buffer (forced past ``rmem_max`` where permitted);
    the size the kernel reports afterwards (Linux reports twice what was granted)."""
    for opt in (SO_RCVBUFFORCE, socket.SO_RCVBUF):
        if opt is None:
            continue
        try:
            sock.setsockopt(socket.SOL_SOCKET, opt, size)
            break
        except OSError:
            continue
    return int(sock.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF))


def _grow_receive_buffer(bus: can.BusABC, size: int = 4 << 20) -> None:
    """A bigger socket receive buffer: a busy reader must not drop datagrams (a real CAN
    controller queue does not drop either).  Forced past net.core.rmem_max where permitted."""
    sock = getattr(getattr(bus, "_multicast", None), "_socket", None)
    if isinstance(sock, socket.socket):
        enlarge_socket_rcvbuf(sock, size)


def open_bus(interface: str, channel: str, **kwargs: Any) -> can.BusABC:
    """Open bus ``channel`` on ``interface`` (one of :data:`INTERFACES`).

    ``kwargs`` go to ``can.Bus`` (e.g. ``receive_own_messages=True``).  Raises
    :class:`BusError` with the interface, channel and reason when it cannot open.
    """
    opts = dict(kwargs)
    if interface == "virtual":
        opts.setdefault("protocol", CanProtocol.CAN_FD)
        try:
            return InProcessBus(channel, **opts)
        except (OSError, can.CanError) as exc:
            raise BusError(f"cannot open interface virtual, channel {channel}: {exc}") from exc
    if interface == "socketcan":
        return _open_socketcan(channel, opts)
    if interface == "udp-netns":
        return _open_udp_netns(channel, opts)
    raise BusError(f"unknown bus interface {interface!r}; expected one of {', '.join(INTERFACES)}")


def detect_default_interface(channel: str = "vcan0") -> DetectedInterface:
    """``socketcan`` if ``channel`` exists and opens, else ``virtual`` (with the reason)."""
    try:
        bus = _open_socketcan(channel, {})
    except BusError as exc:
        return DetectedInterface("virtual", f"socketcan unavailable: {exc}")
    bus.shutdown()
    return DetectedInterface("socketcan", f"socketcan {channel} opened")
