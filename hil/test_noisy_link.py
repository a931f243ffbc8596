"""Uploads across a line that drops, duplicates and flips 1 % of the bytes each way, and
across a line that goes dead mid-upload: never a corrupt table, always old or new verified."""

from __future__ import annotations

import struct

import pytest
import support as su
from noisy_link import NoisyLink
from smadrive import api
from smadrive import protocol as pr
from smadrive.errors import ExitCode, LinkLostError

RATE = 0.01


def table_of(n: int, salt: int, steps: int = 30) -> bytes:
    rows = [
        (100, [(11 * k + 5 * c + salt) % 900 + 50 for c in range(n)])
        for k in range(steps)
    ]
    rows.append((100, [0] * n))
    return su.build_table(n, 100, rows, [("noisy", 0, steps + 1, 0)])


def noisy_link(proxy: NoisyLink, timeout: float = 0.15) -> pr.Link:
    import serial

    port = serial.serial_for_url(proxy.url, timeout=0.01)
    link = pr.Link(port, timeout=timeout, retries=25)
    for _ in range(25):
        try:
            link.connect()
            return link
        except (pr.LinkTimeout, pr.ProtocolError):
            continue
    raise AssertionError("no session across the noisy line after 25 CONNECTs")


def clean_identify(target, proxy: NoisyLink) -> dict:
    proxy.stop()  # the board's port is ours again
    return target.link().identify()


def test_uploads_across_a_noisy_line_complete_and_are_exactly_the_table(target, seed):
    n = target.channels
    proxy = NoisyLink(target.port, RATE, seed).start()
    try:
        link = noisy_link(proxy)
        for salt in (1, 2):
            table = table_of(n, salt)
            res = link.upload(table)
            assert res["crc"] == su.crc_of(table)
        up, down = proxy.stats["host->board"], proxy.stats["board->host"]
        assert up.damaged > 0 and down.damaged > 0, "the line was not noisy"
        print(
            f"noisy line: {up.bytes} bytes up ({up.damaged} damaged), "
            f"{down.bytes} down ({down.damaged} damaged), {link.retransmits} resent"
        )
    finally:
        info = clean_identify(target, proxy)
    assert info["crc"] == su.crc_of(table)
    assert info["slots"][info["active_slot"]]["length"] == len(table)


def test_a_corrupted_table_is_never_accepted_across_a_noisy_line(target, seed):
    n = target.channels
    old = table_of(n, 3)
    target.link().upload(old)
    proxy = NoisyLink(target.port, RATE, seed + 100).start()
    refusals = []
    try:
        link = noisy_link(proxy)
        for k in range(2):
            bad = bytearray(table_of(n, 4 + k, steps=8))
            bad[40 + 97 * k] ^= 1 << k  # damaged after its CRC was computed
            try:
                link.upload(bytes(bad))
            except pr.ProtocolError as e:
                refusals.append(e.name)
            except pr.LinkTimeout:
                refusals.append("link")
            else:
                raise AssertionError(f"corrupted table {k} accepted")
        # A valid table announced with another CRC: refused as well.
        good = table_of(n, 9, steps=8)
        try:
            f = link.request(
                pr.UPLOAD_BEGIN, struct.pack("<II", len(good), su.crc_of(good) ^ 4), 5.0
            )
            link.check(f, "begin")
            for o in range(0, len(good), 64):
                r = link.request(
                    pr.UPLOAD_BLOCK, struct.pack("<I", o) + good[o : o + 64]
                )
                link.check(r, "block")
            link.check(link.request(pr.UPLOAD_END, timeout=10.0), "end")
        except pr.ProtocolError as e:
            refusals.append(e.name)
        else:
            raise AssertionError("a table with the wrong announced CRC was accepted")
    finally:
        info = clean_identify(target, proxy)
    assert refusals == ["E_CRC", "E_CRC", "UPLOAD_CRC"], refusals
    assert info["crc"] == su.crc_of(old)


@pytest.mark.parametrize("where", [0.1, 0.9])
def test_a_line_dead_mid_upload_leaves_the_old_table(target, where):
    n = target.channels
    old, new = table_of(n, 5), table_of(n, 6)
    target.link().upload(old)
    proxy = NoisyLink(target.port, 0.0, 1).start()
    try:
        link = noisy_link(proxy, timeout=0.1)
        link.retries, link.begin_timeout, link.end_timeout = 2, 0.3, 0.3
        proxy.cut_after_up = proxy.up.stats.bytes + int(where * len(new))
        session = _session(target, link)
        with pytest.raises(LinkLostError) as e:
            session.flash(new)
        assert "old table" in str(e.value) and "flash again" in e.value.hint
        assert e.value.code == ExitCode.LINK_LOST
    finally:
        info = clean_identify(target, proxy)
    assert info["crc"] == su.crc_of(old) and info["slots"][info["active_slot"]]["valid"]
    # the board is not stuck: the next upload (a new BEGIN abandons the open one) succeeds
    link = target.link()
    assert link.upload(new)["crc"] == su.crc_of(new)


def test_a_line_dead_after_the_last_byte_leaves_the_new_table_verified(target):
    """The reply to UPLOAD_END is lost: the host cannot know, identify tells it."""
    n = target.channels
    old, new = table_of(n, 7), table_of(n, 8)
    target.link().upload(old)
    proxy = NoisyLink(target.port, 0.0, 1).start()
    try:
        link = noisy_link(proxy, timeout=0.1)
        link.retries, link.end_timeout = 2, 0.3
        send = link.send

        def send_then_cut(wire: bytes) -> None:
            if wire == pr.frame(pr.UPLOAD_END, link.seq):  # all blocks acknowledged
                proxy.cut_after_up = proxy.up.stats.bytes + len(wire)
            send(wire)

        link.send = send_then_cut
        with pytest.raises(pr.LinkTimeout):
            link.upload(new)
        assert proxy.cut_after_up is not None and proxy.dead
    finally:
        info = clean_identify(target, proxy)
    assert info["crc"] == su.crc_of(new) and info["slots"][info["active_slot"]]["valid"]


def _session(target, link) -> api.Session:
    class View:
        address = target.address
        port = link.port

        def alive(self):
            return target.alive()

        def close(self):
            pass

    s = api.Session(View())
    s.link = link
    return s
