"""The udp-netns kernel filter: the BPF program, run by a small classic-BPF interpreter on
python-can datagrams, drops exactly the frames the receive filters drop, and nothing else."""

from __future__ import annotations

import can
import pytest
from can.interfaces.udp_multicast.utils import pack_message

from hilbench.bus.udp import bpf_program


def run_bpf(prog: list[tuple[int, int, int, int]], pkt: bytes) -> int:
    """Classic BPF, the subset bpf_program emits (absolute byte/half loads, jumps, ret)."""
    a, pc = 0, 0
    while True:
        code, jt, jf, k = prog[pc]
        pc += 1
        if code == 0x30:  # ld b [k]
            if k >= len(pkt):
                return 0
            a = pkt[k]
        elif code == 0x28:  # ld h [k]
            if k + 2 > len(pkt):
                return 0
            a = int.from_bytes(pkt[k : k + 2], "big")
        elif code == 0x15:  # jeq
            pc += jt if a == k else jf
        elif code == 0x35:  # jge
            pc += jt if a >= k else jf
        elif code == 0x05:  # ja
            pc += k
        elif code == 0x06:  # ret
            return k
        else:
            raise AssertionError(f"unexpected opcode {code:#x}")


def _datagram(arb: int, *, ts: float = 1.25, ext: bool = False) -> bytes:
    msg = can.Message(arbitration_id=arb, is_extended_id=ext, data=b"\x01\x02", timestamp=ts)
    return b"\0" * 8 + pack_message(msg)  # the UDP header, then python-can's payload


@pytest.mark.parametrize("ids", [{0x060}, {0x0A0, 0x7F, 0x120}, set(range(0x100, 0x140))])
def test_bpf_drops_exactly_the_other_ids(ids: set[int]) -> None:
    prog = bpf_program(frozenset(ids))
    for arb in [*range(0, 0x800, 7), 0x060, 0x07F, 0x080, 0x0A0, 0x0FF, 0x100, 0x120, 0x7FF]:
        assert bool(run_bpf(prog, _datagram(arb))) == (arb in ids), hex(arb)


def test_bpf_accepts_what_it_cannot_read() -> None:
    prog = bpf_program(frozenset({0x060}))
    assert run_bpf(prog, _datagram(0x1ABCDEF, ext=True))  # uint32 id: userspace decides
    assert run_bpf(prog, _datagram(0x061, ts=0))  # int timestamp: another layout
    assert run_bpf(prog, b"\0" * 8 + b"\x81\xa1x\x00")  # not python-can's map
