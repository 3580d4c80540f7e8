"""Request/reply exchanges with J60 motors over a python-can bus.

The J60 answers each request with exactly one frame and never streams, so an exchange is:
drop whatever is left on the bus from before (late replies, foreign traffic), send the
requests, then collect one reply per request until a deadline. Frames that are not the
expected reply are counted, never trusted: a late reply of the previous cycle must not pass
for this cycle's feedback.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

import can

from .protocol import Command, ProtocolError, check_length, parse_id, reply_id, request_id


def open_bus(interface: str, channel: str, bitrate: int) -> can.BusABC:
    """Open a python-can bus; `virtual` needs no bitrate, SocketCAN takes it from `ip link`."""
    kwargs = {} if interface in ("virtual", "socketcan") else {"bitrate": bitrate}
    return can.Bus(interface=interface, channel=channel, receive_own_messages=False, **kwargs)


@dataclass
class BusCounters:
    """What the bus delivered besides the expected replies (reported in diagnostics)."""

    sent: int = 0
    replies: int = 0
    missed: int = 0  # no (valid) reply before the deadline
    malformed: int = 0  # right id, wrong length (or remote / error frame)
    foreign: int = 0  # an id that is no reply we asked for (other devices, wrong id)
    late: int = 0  # a reply of ours that arrived after its deadline
    send_errors: int = 0
    last_malformed: str = ""
    last_foreign: str = ""


@dataclass(frozen=True)
class Request:
    command: Command
    motor_id: int
    payload: bytes = b""


@dataclass
class J60Bus:
    """Exchanges over one bus. Not thread-safe: one loop owns it."""

    bus: can.BusABC
    clock: Callable[[], float] = time.time  # stamps "when it went on the bus"
    counters: BusCounters = field(default_factory=BusCounters)
    _ours: set[int] = field(default_factory=set)

    def drain(self) -> None:
        """Read and classify everything already waiting on the bus."""
        while (msg := self.bus.recv(timeout=0.0)) is not None:
            self._classify_stray(msg)

    def _classify_stray(self, msg: can.Message) -> None:
        if not msg.is_extended_id and not msg.is_error_frame and msg.arbitration_id in self._ours:
            self.counters.late += 1
        else:
            self.counters.foreign += 1
            self.counters.last_foreign = _describe(msg)

    def exchange(self, requests: list[Request], timeout_s: float) -> tuple[float, list[bytes | None]]:
        """Send `requests` back to back, wait up to `timeout_s` for their replies.

        Returns (self.clock() just before the first frame went out, one payload per request or
        None when missed). Payloads have the length the protocol gives for the command.
        """
        self.drain()
        pending: dict[int, int] = {}
        for i, req in enumerate(requests):
            rid = reply_id(req.command, req.motor_id)
            if rid in pending:
                raise ValueError(f"two requests in one exchange expect the same reply id {rid:#x}")
            pending[rid] = i
            self._ours.add(rid)
        results: list[bytes | None] = [None] * len(requests)
        sent_at = self.clock()
        deadline = time.monotonic() + timeout_s
        for req in requests:
            msg = can.Message(arbitration_id=request_id(req.command, req.motor_id),
                              data=req.payload, is_extended_id=False)
            try:
                self.bus.send(msg)
                self.counters.sent += 1
            except can.CanError:
                self.counters.send_errors += 1
        while pending:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                break
            msg = self.bus.recv(timeout=remaining)
            if msg is None:
                break
            index = None if msg.is_extended_id or msg.is_error_frame else pending.get(msg.arbitration_id)
            if index is None:
                self._classify_stray(msg)
                continue
            try:
                if msg.is_remote_frame:
                    raise ProtocolError("remote frame where a reply was expected")
                results[index] = check_length(requests[index].command, bytes(msg.data), reply=True)
                self.counters.replies += 1
            except ProtocolError as exc:
                # The real reply may still follow: keep waiting for it.
                self.counters.malformed += 1
                self.counters.last_malformed = f"{_describe(msg)}: {exc}"
                continue
            del pending[msg.arbitration_id]
        self.counters.missed += len(pending)
        return sent_at, results

    def ask(self, request: Request, timeout_s: float) -> bytes | None:
        """One request, one reply (configuration commands)."""
        return self.exchange([request], timeout_s)[1][0]

    def shutdown(self) -> None:
        self.bus.shutdown()


def _describe(msg: can.Message) -> str:
    try:
        fid = parse_id(msg.arbitration_id) if not msg.is_extended_id else None
        what = f"{fid.command.name} motor {fid.motor_id}{' reply' if fid.from_motor else ''}" if fid else "extended"
    except ProtocolError:
        what = "unknown"
    return f"id {msg.arbitration_id:#05x} ({what}) data {bytes(msg.data).hex()}"
