"""Power cuts during an upload, at seeded random points: the old table always boots.

Two kinds of cut: the board is killed after the host has sent a random number of the
upload's bytes (any emulated board that can be killed: posix SIGKILL, QEMU killed), and, on
posix, the port itself dies at a random flash byte operation (--power-cut-after-bytes N),
which reaches the erase, table, header and commit-marker phases exactly. The number of
points per run is board data (cut_points); the seed is --seed.
"""

from __future__ import annotations

import random
import struct
import time

import pytest
import support as su
from smadrive import protocol as pr


class Cut(Exception):
    pass


class CutPort:
    """A port that passes `budget` written bytes through, then no more (the power is cut)."""

    def __init__(self, port, budget: int):
        self.port, self.budget = port, budget

    def write(self, data: bytes) -> int:
        if self.budget <= 0:
            raise Cut()
        part = data[: self.budget]
        self.budget -= len(part)
        self.port.write(part)
        if len(part) < len(data):
            raise Cut()
        return len(data)

    def read(self, n):
        return self.port.read(n)

    @property
    def in_waiting(self):
        return self.port.in_waiting


def new_table(n: int) -> bytes:
    """A larger table (a dozen blocks) with its own CRC."""
    steps = [(100, [(7 * k + 3 * c) % 900 + 50 for c in range(n)]) for k in range(40)]
    steps.append((100, [0] * n))
    return su.build_table(n, 100, steps, [("new", 0, 41, 0)])


def upload_wire_bytes(table: bytes) -> int:
    """Bytes a clean upload sends: BEGIN, 256-byte blocks, END (protocol.md 6.3)."""
    n = len(
        pr.frame(pr.UPLOAD_BEGIN, 0, struct.pack("<II", len(table), su.crc_of(table)))
    )
    for o in range(0, len(table), 256):
        n += len(
            pr.frame(pr.UPLOAD_BLOCK, 0, struct.pack("<I", o) + table[o : o + 256])
        )
    return n + len(pr.frame(pr.UPLOAD_END, 0))


def assert_boots_with(target, table: bytes, crcs: set[int] | None = None) -> int:
    """After a reboot: the active table is `table` (or one of `crcs`), verified, every coil
    off, and it runs."""
    link = target.link()
    info = link.identify()
    want = crcs or {su.crc_of(table)}
    assert info["crc"] in want, f"boots with 0x{info['crc']:08X}"
    assert info["slots"][info["active_slot"]]["valid"]
    st = link.status()
    assert st["state"] == "idle" and st["levels"] == 0 and not st["uploading"]
    if info["crc"] == su.crc_of(table):
        link.telemetry(pr.EDGES | pr.EVENTS)
        link.run(0)
        evs = su.wait_for(link, lambda evs: len(su.edges(evs)) >= 10)
        link.stop()
        ref = su.reference_of(table, evs, until=su.edges(evs)[9][0])
        assert su.edges(evs)[:10] == ref.edges[:10], "the surviving table does not play"
        link.telemetry(0)
    return info["crc"]


@pytest.mark.destructive
def test_a_reset_at_random_points_of_an_upload_keeps_the_old_table(target, seed):
    n = target.channels
    old, new = su.walk_table(n, salt=11), new_table(n)
    target.link().upload(old)
    total = upload_wire_bytes(new)
    rng = random.Random(seed)
    points = sorted(rng.randrange(total) for _ in range(target.data.cut_points))
    for cut in points:
        link = target.link()
        link.port = CutPort(target.port, cut)
        with pytest.raises(Cut):
            link.upload(new)
        time.sleep(0.05)  # let the board act on what it received
        target.kill()
        target.boot()
        assert_boots_with(target, old)
    print(f"reset after upload byte {points} of {total}: old table each time")
    # and the board is not bricked: the new table goes in
    assert target.link().upload(new)["crc"] == su.crc_of(new)
    target.kill()
    target.boot()
    assert_boots_with(target, new)


@pytest.mark.destructive
def test_a_power_cut_at_random_flash_operations_keeps_one_verified_table(target, seed):
    if not target.data.flash_cut:
        pytest.skip(f"{target.data.name}: no exact flash cut points (posix only)")
    n = target.channels
    old, new = su.walk_table(n, salt=12), new_table(n)
    target.link().upload(old)
    padded = (len(new) + 3) // 4 * 4
    erase = 16384
    ops = erase + padded + 24 + 4  # erase, table bytes, slot header, commit marker
    rng = random.Random(seed * 7919)
    # one cut in each phase, the rest anywhere
    points = [
        rng.randrange(erase),
        erase + rng.randrange(padded),
        erase + padded + rng.randrange(24),
        erase + padded + 24 + rng.randrange(4),
    ] + [rng.randrange(ops) for _ in range(max(0, target.data.cut_points - 4))]
    survived = 0
    for cut in points:
        target.boot(extra=["--power-cut-after-bytes", str(cut)])
        link = target.link(timeout=0.3, retries=2)
        link.begin_timeout = link.end_timeout = 1.0
        with pytest.raises((pr.LinkTimeout, pr.ProtocolError, OSError)):
            link.upload(new)
        assert target.wait_exit(5) == 75, f"cut {cut}: the power cut did not happen"
        target.close_port()
        target.boot()
        # A cut inside the marker's last byte may leave it complete (docs/firmware.md):
        # then the new table, complete and verified, boots; never neither, never a mix.
        either = {su.crc_of(old), su.crc_of(new)} if cut == ops - 1 else None
        assert_boots_with(target, old, either)
        if target.link().identify()["crc"] == su.crc_of(new):
            target.link().upload(old)  # back to the old one for the next cut
        survived += 1
    print(f"flash cuts at {sorted(points)} of {ops} operations: {survived} survived")
    assert survived == len(points)


@pytest.mark.destructive
def test_a_power_cut_at_every_flash_write_of_an_upload_keeps_one_verified_table(target):
    """posix: a cut at every table, header and commit-marker byte operation of an upload, and
    at every 64th of the erase (issue 7 item 3; firmware/tests/test_store.c does every byte
    of the erase too, in RAM). Reports the count tried and survived."""
    if not target.data.flash_cut:
        pytest.skip(f"{target.data.name}: no exact flash cut points (posix only)")
    n = target.channels
    old, new = su.walk_table(n, salt=15), su.walk_table(n, salt=16)
    target.link().upload(old)
    erase, padded = 16384, (len(new) + 3) // 4 * 4
    ops = erase + padded + 24 + 4
    points = list(range(0, erase, 64)) + list(range(erase, ops))
    survived, new_won = 0, 0
    for cut in points:
        target.boot(extra=["--power-cut-after-bytes", str(cut)])
        link = target.link(timeout=0.3, retries=2)
        link.begin_timeout = link.end_timeout = 1.0
        with pytest.raises((pr.LinkTimeout, pr.ProtocolError, OSError)):
            link.upload(new)
        assert target.wait_exit(5) == 75, f"cut {cut}: the power cut did not happen"
        target.boot()
        link = target.link()
        info = link.identify()
        ok = {su.crc_of(old), su.crc_of(new)} if cut == ops - 1 else {su.crc_of(old)}
        assert info["crc"] in ok, f"cut at flash operation {cut}: 0x{info['crc']:08X}"
        assert (
            info["slots"][info["active_slot"]]["valid"] and link.status()["levels"] == 0
        )
        if info["crc"] == su.crc_of(new):
            new_won += 1
            link.upload(old)
        survived += 1
    print(f"flash cuts: {len(points)} tried, {survived} survived ({new_won} at the last "
          f"marker byte booted the new table)")  # fmt: skip
    assert survived == len(points)
