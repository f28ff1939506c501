"""The Arduino stand-in's serial line served over TCP, for hosts that cannot open its pty (other containers).

A pty cannot be shared between containers, so in the compose `sim` profile the replay service serves the
stand-in's line on a TCP port (`ROBOT_SERIAL_TCP=0.0.0.0:5760`) and the motor bridge opens
`socket://replay:5760` with pyserial's `serial_for_url` handler. The bytes are the line's, unchanged and
still paced by the stand-in at the board's baud rate; TCP adds only its own latency (TCP_NODELAY).

One client at a time, as a serial port has one host: a new connection replaces the old one (a restarted
bridge reconnects while the router may not yet have noticed the old one gone). While no client is connected
the board's bytes are read and dropped, as on a line nobody listens to, so a new client starts with fresh
telemetry. Counters: clients accepted and replaced, bytes each way, bytes dropped with no client.
"""

from __future__ import annotations

import errno
import logging
import os
import select
import socket
import threading


def parse_hostport(text: str) -> tuple[str, int]:
    """'HOST:PORT' (HOST may be empty for all interfaces) -> (host, port); ValueError otherwise."""
    host, sep, port = text.strip().rpartition(":")
    if not sep or not port.isdigit() or not 0 < int(port) < 65536:
        raise ValueError(f"{text!r} must be HOST:PORT with a port in 1-65535 (e.g. 0.0.0.0:5760)")
    return host.strip("[]") or "0.0.0.0", int(port)


class SerialTcpServer:
    """Serve the tty at `tty_path` (the pty's slave side) to one TCP client at a time, on a thread."""

    def __init__(self, tty_path: str, host: str, port: int, log: logging.Logger | None = None):
        self.log = log or logging.getLogger("serial_tcp")
        self.tty_path = tty_path
        self._fd = os.open(tty_path, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
        try:
            self._server = socket.create_server((host, port), backlog=2)
        except OSError:
            os.close(self._fd)
            raise
        self.address = self._server.getsockname()[:2]
        self._client: socket.socket | None = None
        self._peer = ""
        self.counters = {"tcp_clients": 0, "tcp_replaced": 0, "tcp_to_client": 0, "tcp_from_client": 0,
                         "tcp_dropped_no_client": 0, "tcp_dropped_tty_full": 0}
        self._stop = threading.Event()
        self._wake_r, self._wake_w = os.pipe()
        self._thread = threading.Thread(target=self._loop, name="serial-tcp", daemon=True)
        self._thread.start()
        self.log.info("serial line %s served on tcp %s:%d", tty_path, *self.address)

    @property
    def connected(self) -> bool:
        return self._client is not None

    def close(self) -> None:
        self._stop.set()
        os.write(self._wake_w, b"x")
        self._thread.join(timeout=2.0)
        self._drop_client("server closing")
        for closer in (self._server.close, lambda: os.close(self._fd), lambda: os.close(self._wake_r),
                       lambda: os.close(self._wake_w)):
            try:
                closer()
            except OSError:
                pass

    # ---- the loop ---------------------------------------------------------------------------------
    def _drop_client(self, why: str) -> None:
        c, self._client = self._client, None
        if c is not None:
            self.log.info("serial client %s gone (%s)", self._peer, why)
            try:
                c.close()
            except OSError:
                pass

    def _accept(self) -> None:
        try:
            c, addr = self._server.accept()
        except OSError:
            return
        if self._client is not None:
            self.counters["tcp_replaced"] += 1
            self._drop_client(f"replaced by {addr[0]}:{addr[1]}")
        c.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        c.settimeout(1.0)  # a client that stops reading for a second is dropped, not waited for
        self._client, self._peer = c, f"{addr[0]}:{addr[1]}"
        self.counters["tcp_clients"] += 1
        self.log.info("serial client %s connected", self._peer)

    def _from_tty(self) -> None:
        try:
            data = os.read(self._fd, 4096)
        except (BlockingIOError, InterruptedError):
            return
        except OSError as e:
            if e.errno == errno.EIO:  # the stand-in closed its side
                self._stop.set()
            return
        if not data:
            return
        if self._client is None:
            self.counters["tcp_dropped_no_client"] += len(data)
            return
        try:
            self._client.sendall(data)
            self.counters["tcp_to_client"] += len(data)
        except OSError as e:
            self._drop_client(f"send failed: {e}")

    def _from_client(self) -> None:
        assert self._client is not None
        try:
            data = self._client.recv(4096)
        except OSError as e:
            self._drop_client(f"receive failed: {e}")
            return
        if not data:
            self._drop_client("disconnected")
            return
        self.counters["tcp_from_client"] += len(data)
        try:
            n = os.write(self._fd, data)
        except (BlockingIOError, InterruptedError):
            n = 0
        except OSError:
            n = 0
        self.counters["tcp_dropped_tty_full"] += len(data) - n

    def _loop(self) -> None:
        while not self._stop.is_set():
            watch = [self._fd, self._server, self._wake_r] + ([self._client] if self._client is not None else [])
            try:
                ready, _, _ = select.select(watch, [], [], 1.0)
            except (OSError, ValueError):
                break
            if self._stop.is_set():
                break
            if self._server in ready:
                self._accept()
            if self._fd in ready:
                self._from_tty()
            if self._client is not None and self._client in ready:
                self._from_client()
