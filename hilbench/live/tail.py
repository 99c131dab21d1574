"""Complete lines appended to a file since the previous read: how the live model follows
bus.log and vcu.csv of a running run (docs/toolbox.md)."""

from __future__ import annotations

from pathlib import Path

__all__ = ["TailReader"]

_MAX_LINE = 4096
"""A partial line longer than this (bytes) is not a candump line: dropped, counted malformed."""


class TailReader:
    """Complete lines appended to a file since the previous read (``tail -f`` by offset).

    The file may not exist yet.  A last line without its newline stays pending until it is
    complete.  A file that shrinks (rewritten from the start) is read again from offset 0 and
    ``restarts`` counts it.
    """

    def __init__(self, path: Path) -> None:
        self.path = path
        self.offset = 0
        self.restarts = 0
        self.dropped = 0
        self.eof = False
        self._tail = b""

    @property
    def pending(self) -> int:
        """Bytes of an incomplete last line held back (B)."""
        return len(self._tail)

    def read_lines(self, max_bytes: int) -> list[str]:
        """The complete new lines (without newline), reading at most ``max_bytes`` bytes."""
        try:
            size = self.path.stat().st_size
        except FileNotFoundError:
            self.eof = True
            return []
        if size < self.offset:
            self.offset, self._tail = 0, b""
            self.restarts += 1
        if size == self.offset:
            self.eof = True
            return []
        with self.path.open("rb") as fh:
            fh.seek(self.offset)
            data = fh.read(max(1, max_bytes))
        self.offset += len(data)
        self.eof = self.offset >= size
        data = self._tail + data
        cut = data.rfind(b"\n")
        if cut < 0:
            self._tail = data
            lines: list[str] = []
        else:
            self._tail = data[cut + 1 :]
            lines = data[:cut].decode("ascii", errors="replace").split("\n")
        if len(self._tail) > _MAX_LINE:
            self._tail = b""
            self.dropped += 1
        return lines
