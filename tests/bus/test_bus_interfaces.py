"""Bus factory: socketcan refusal, udp-netns in a private namespace (the behaviour every backend
shares, back to back: tests/bus/test_backends.py)."""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from hilbench.bus import (
    detect_default_interface,
    netns_available,
    netns_exec_prefix,
    netns_isolation,
    open_bus,
    private_netns,
    udp_group_for,
)
from hilbench.bus.netns import list_netns
from hilbench.errors import BusError
from tests.helpers import ROOT

PEER = Path(__file__).resolve().parent / "netns_peer.py"


def _need_netns() -> None:
    ok, reason = netns_available()
    if not ok:
        print(f"skipping: ip netns unavailable: {reason}")
        pytest.skip(f"ip netns unavailable: {reason}")


@pytest.fixture(autouse=True)
def no_leftover_virtual_buses() -> Iterator[None]:
    """Fail a test that leaves a virtual bus of its own open."""
    yield
    from hilbench.bus import inproc

    left = [
        ch for ch, open_ in inproc._CHANNELS.items() if ch.startswith("hilbench-test") and open_
    ]
    assert not left, f"virtual buses left open: {left}"


@pytest.fixture
def no_leftover_namespaces() -> Iterator[None]:
    before = set(list_netns()) if netns_available()[0] else set()
    yield
    if netns_available()[0]:
        assert set(list_netns()) == before


def test_unknown_interface() -> None:
    with pytest.raises(BusError, match="unknown bus interface 'pcan'"):
        open_bus("pcan", "x")


def test_socketcan_opens_or_names_interface_channel_and_reason() -> None:
    try:
        bus = open_bus("socketcan", "vcan0")
    except BusError as exc:
        text = str(exc)
        assert "socketcan" in text and "vcan0" in text
        if "Errno 97" in text:
            assert "no CAN support" in text
        assert detect_default_interface().interface == "virtual"
        assert detect_default_interface().reason.startswith("socketcan unavailable")
    else:
        bus.shutdown()
        assert detect_default_interface().interface == "socketcan"


def test_udp_netns_refused_outside_a_private_namespace() -> None:
    if netns_isolation().private:
        pytest.skip("this process already runs in a lo-only namespace")
    with pytest.raises(BusError, match="refusing to open interface udp-netns"):
        open_bus("udp-netns", "vcan0")


def test_udp_group_names() -> None:
    assert udp_group_for("239.1.2.3") == "239.1.2.3"
    assert udp_group_for("vcan0") == udp_group_for("vcan0")
    assert udp_group_for("vcan0").startswith("239.192.")
    assert udp_group_for("vcan0") != udp_group_for("vcan1")
    for bad in ("10.0.0.1", "ff02::1"):
        with pytest.raises(BusError, match="IPv4 multicast"):
            udp_group_for(bad)


@pytest.mark.slow
@pytest.mark.netns
def test_udp_netns_two_processes_exchange_frames(no_leftover_namespaces: None) -> None:
    _need_netns()
    n = 5
    with private_netns() as ns:
        prefix = netns_exec_prefix(ns)
        rx = subprocess.Popen(
            [*prefix, sys.executable, str(PEER), "rx", "vcan0", str(n)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            cwd=ROOT,
        )
        try:
            assert rx.stdout is not None
            ready = json.loads(rx.stdout.readline() or "{}")
            assert ready.get("ready"), rx.stderr.read() if rx.stderr else ""
            assert ready["isolation"] == "the only network interface is lo"
            tx = subprocess.run(
                [*prefix, sys.executable, str(PEER), "tx", "vcan0", str(n)],
                capture_output=True,
                check=False,
                text=True,
                timeout=60,
                cwd=ROOT,
            )
            assert tx.returncode == 0, tx.stderr
            out, err = rx.communicate(timeout=60)
        finally:
            if rx.poll() is None:
                rx.kill()
                rx.wait()
        assert rx.returncode == 0, err
    got = [json.loads(line) for line in out.splitlines()]
    assert [g["name"] for g in got] == ["VCU_TargetAngle", "CLK_Tick"] * n
    assert all(g["ok"] for g in got)
    assert all(g["fd"] for g in got if g["name"] == "VCU_TargetAngle")
    assert ns not in list_netns()


@pytest.mark.slow
@pytest.mark.netns
def test_udp_netns_filters_early_and_reads_plain_python_can(
    no_leftover_namespaces: None,
) -> None:
    """The filtered udp bus receives a plain python-can udp_multicast sender's frames (same
    wire format) and hands out only those its filter passes."""
    _need_netns()
    n = 4
    with private_netns() as ns:
        prefix = netns_exec_prefix(ns)
        rx = subprocess.Popen(
            [*prefix, sys.executable, str(PEER), "rx-ticks", "vcan0", str(n)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            cwd=ROOT,
        )
        try:
            assert rx.stdout is not None
            assert json.loads(rx.stdout.readline() or "{}").get("ready")
            tx = subprocess.run(
                [*prefix, sys.executable, str(PEER), "tx-plain", "vcan0", str(n)],
                capture_output=True,
                check=False,
                text=True,
                timeout=60,
                cwd=ROOT,
            )
            assert tx.returncode == 0, tx.stderr
            out, err = rx.communicate(timeout=60)
        finally:
            if rx.poll() is None:
                rx.kill()
                rx.wait()
        assert rx.returncode == 0, err
    *got, info = [json.loads(line) for line in out.splitlines()]
    assert [g["name"] for g in got] == ["CLK_Tick"] * n and all(g["ok"] for g in got)
    # the commands were dropped by the kernel filter: none reached the receive path
    assert info == {"kernel_filter": True, "user_dropped": 0}


@pytest.mark.netns
def test_private_netns_deleted_on_error(no_leftover_namespaces: None) -> None:
    _need_netns()
    with pytest.raises(RuntimeError, match="boom"), private_netns() as ns:
        assert ns in list_netns()
        raise RuntimeError("boom")
    assert ns not in list_netns()


@pytest.mark.netns
def test_private_netns_refuses_existing_and_bad_names(no_leftover_namespaces: None) -> None:
    _need_netns()
    with private_netns() as ns:
        with pytest.raises(BusError, match="already exists"), private_netns(ns):
            pass
        assert ns in list_netns()  # the outer one is untouched
    with pytest.raises(BusError, match="invalid network namespace name"), private_netns("a b"):
        pass


@pytest.mark.slow
@pytest.mark.netns
def test_vcan_up_gives_a_reason_inside_a_namespace(no_leftover_namespaces: None) -> None:
    _need_netns()
    code = "from hilbench.bus import vcan_up; r = vcan_up('vcan0'); print(int(r.ok), r.reason)"
    with private_netns() as ns:
        r = subprocess.run(
            [*netns_exec_prefix(ns), sys.executable, "-c", code],
            capture_output=True,
            check=False,
            text=True,
            timeout=60,
            cwd=ROOT,
        )
    assert r.returncode == 0, r.stderr
    ok, reason = r.stdout.strip().split(" ", 1)
    assert reason
    if ok == "0":
        assert "vcan0" in reason and "kernel" in reason
    else:
        assert reason.startswith("vcan0 is up")


def test_receive_buffer_is_forced_past_rmem_max() -> None:
    """Python does not export SO_RCVBUFFORCE; without it a vcan0 reader holds ~550 frames
    and the recorder behind a fuzzer lost frames in the vcan VM."""
    import os
    import socket

    from hilbench.bus.factory import SO_RCVBUFFORCE, enlarge_socket_rcvbuf

    assert SO_RCVBUFFORCE == 33  # Linux's value (asm-generic/socket.h)
    rmem_max = int(Path("/proc/sys/net/core/rmem_max").read_text())
    want = 2 * rmem_max + (1 << 20)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        got = enlarge_socket_rcvbuf(sock, want)
    if os.geteuid() == 0:  # CAP_NET_ADMIN: forced (the kernel reports twice the grant)
        assert got == 2 * want
    else:  # capped at rmem_max, no error
        assert got == 2 * rmem_max
