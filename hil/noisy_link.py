"""A noisy serial line between a host and a board: a TCP man-in-the-middle that drops,
duplicates and flips bytes, seeded, in each direction; it can also cut the line.

    proxy = NoisyLink("/tmp/sma.pty", rate=0.01, seed=1)   # a pyserial URL or an open port
    proxy.start()
    port = serial.serial_for_url(proxy.url, timeout=0.02)    # socket://127.0.0.1:PORT
    ...
    proxy.cut()      # the line goes dead both ways (a cable pulled)
    proxy.stop(); print(proxy.stats)

From the shell (e.g. in front of a real board): python hil/noisy_link.py /dev/ttyACM0
--listen 5555 --rate 0.01 --seed 1, then point a host at socket://127.0.0.1:5555.

Each byte is, with probability `rate`, damaged in one of three ways chosen evenly: dropped,
duplicated, or one random bit flipped. Each direction has its own seeded generator, so a
run is repeatable for the same byte stream.
"""

from __future__ import annotations

import argparse
import random
import socket
import threading
import time
from dataclasses import dataclass, field
from typing import Self


@dataclass
class Stats:
    bytes: int = 0
    dropped: int = 0
    duplicated: int = 0
    flipped: int = 0

    @property
    def damaged(self) -> int:
        return self.dropped + self.duplicated + self.flipped


@dataclass
class Noise:
    """Seeded byte damage for one direction."""

    rate: float
    seed: int
    stats: Stats = field(default_factory=Stats)

    def __post_init__(self):
        self.rng = random.Random(self.seed)

    def apply(self, data: bytes) -> bytes:
        out = bytearray()
        for b in data:
            self.stats.bytes += 1
            r = self.rng.random()
            if r >= self.rate:
                out.append(b)
                continue
            how = self.rng.randrange(3)
            if how == 0:
                self.stats.dropped += 1
            elif how == 1:
                self.stats.duplicated += 1
                out += bytes([b, b])
            else:
                self.stats.flipped += 1
                out.append(b ^ (1 << self.rng.randrange(8)))
        return bytes(out)


class NoisyLink:
    """Listens on 127.0.0.1 (one client at a time); forwards to and from the board's URL."""

    def __init__(self, board, rate: float = 0.01, seed: int = 1, port: int = 0):
        """`board`: a pyserial URL, or a port already open on the board (it is then used
        with a short read timeout and left open at stop())."""
        if isinstance(board, str):
            import serial

            self.board = serial.serial_for_url(board, baudrate=115200, timeout=0.005)
            self.owns_board = True
        else:
            self.board = board
            self.board.timeout = 0.005
            self.owns_board = False
        self.up = Noise(rate, seed * 2 + 1)  # host -> board
        self.down = Noise(rate, seed * 2 + 2)  # board -> host
        self.server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.server.bind(("127.0.0.1", port))
        self.server.listen(1)
        self.server.settimeout(0.05)
        self.url = f"socket://127.0.0.1:{self.server.getsockname()[1]}"
        self.client: socket.socket | None = None
        self.running = False
        self.dead = False  # cut(): nothing passes any more
        self.cut_after_up: int | None = (
            None  # cut once this many host bytes went through
        )
        self.threads: list[threading.Thread] = []

    @property
    def stats(self) -> dict[str, Stats]:
        return {"host->board": self.up.stats, "board->host": self.down.stats}

    def start(self) -> NoisyLink:
        self.running = True
        for fn in (self._accept_and_pump_up, self._pump_down):
            t = threading.Thread(target=fn, daemon=True)
            t.start()
            self.threads.append(t)
        return self

    def cut(self) -> None:
        """The line goes dead both ways (the proxy keeps running, passing nothing)."""
        self.dead = True

    def heal(self) -> None:
        self.dead = False
        self.cut_after_up = None

    def _accept_and_pump_up(self) -> None:
        while self.running:
            if self.client is None:
                try:
                    c, _ = self.server.accept()
                except (TimeoutError, OSError):
                    continue
                c.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
                c.settimeout(0.005)
                self.client = c
            try:
                data = self.client.recv(4096)
            except TimeoutError:
                continue
            except OSError:
                data = b""
            if not data:
                self._drop_client()
                continue
            if self.cut_after_up is not None:
                room = self.cut_after_up - self.up.stats.bytes
                if room <= len(data):
                    data = data[: max(0, room)]
                    self.dead = True
                    self.board.write(self.up.apply(data))
                    continue
            if not self.dead:
                self.board.write(self.up.apply(data))

    def _pump_down(self) -> None:
        while self.running:
            try:
                data = self.board.read(4096)
            except OSError:
                time.sleep(0.01)
                continue
            c = self.client
            if not data or c is None or self.dead:
                continue
            try:
                c.sendall(self.down.apply(data))
            except OSError:
                self._drop_client()

    def _drop_client(self) -> None:
        if self.client is not None:
            try:
                self.client.close()
            except OSError:
                pass
        self.client = None

    def stop(self) -> None:
        self.running = False
        for t in self.threads:
            t.join(timeout=2)
        self._drop_client()
        self.server.close()
        if self.owns_board:
            self.board.close()

    def __enter__(self) -> Self:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "board", help="pyserial URL of the board (/dev/ttyACM0, socket://...)"
    )
    ap.add_argument(
        "--listen", type=int, default=0, help="local TCP port (default: any)"
    )
    ap.add_argument("--rate", type=float, default=0.01, help="damaged bytes per byte")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    link = NoisyLink(args.board, args.rate, args.seed, args.listen).start()
    print(link.url, flush=True)
    try:
        while True:
            time.sleep(5)
            s = link.stats
            print(
                " ".join(
                    f"{k}: {v.bytes} bytes, {v.damaged} damaged" for k, v in s.items()
                ),
                flush=True,
            )
    except KeyboardInterrupt:
        link.stop()


if __name__ == "__main__":
    main()
