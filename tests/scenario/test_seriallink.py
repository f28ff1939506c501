"""The lockstep serial line (scenario.seriallink): the board's bytes reach the motor bridge's reader only when
the hub is idle (quiet()), and quiet() returns once the reader has taken and handled them all."""

from __future__ import annotations

import threading

import pytest

from scenario.seriallink import MemorySerial


class Reader:
    """The motor bridge's serial thread in miniature: read, handle (record), read again."""

    def __init__(self, line: MemorySerial):
        self.line, self.got, self.handled = line, bytearray(), threading.Event()
        self.t = threading.Thread(target=self._loop, daemon=True)
        self.t.start()

    def _loop(self) -> None:
        while True:
            try:
                data = self.line.read(max(1, self.line.in_waiting))
            except OSError:
                return
            self.got += data
            self.handled.set()


@pytest.fixture
def line():
    ln = MemorySerial()
    r = Reader(ln)
    ln.wait_reader(timeout=5.0)
    yield ln, r
    ln.close()
    r.t.join(timeout=5.0)


def test_the_boards_bytes_reach_the_reader_only_at_quiet(line):
    ln, r = line
    ln.board_write(b"\x05abc\x00\x03d")  # one complete frame and the start of the next
    assert not r.handled.wait(0.2), "the reader got bytes before the hub was idle"
    assert ln.quiet()
    assert bytes(r.got) == b"\x05abc\x00"  # everything up to the last delimiter, handled when quiet() returns
    ln.board_write(b"e\x00")
    assert bytes(r.got) == b"\x05abc\x00"
    assert ln.quiet()
    assert bytes(r.got) == b"\x05abc\x00\x03de\x00"


def test_quiet_with_nothing_written_returns_at_once_and_a_reset_drops_what_was_not_handed_over(line):
    ln, r = line
    assert ln.quiet() and not r.got
    ln.board_write(b"\x02x\x00")
    ln.reset_input_buffer()
    assert ln.quiet() and not r.got
    ln.board_write(b"\x02y\x00")
    assert ln.quiet() and bytes(r.got) == b"\x02y\x00"
