"""Tests of smadrive.table: byte layout, validation order and locations, canonical text."""

from __future__ import annotations

import struct

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from smadrive.table import (
    ErrorCode,
    Pattern,
    Table,
    TableError,
    canonical_text,
    computed_length,
    crc32,
    decode,
    encode,
    name_ok,
)

from smadrive_testing import VECTORS, coil_type, table_of

E = ErrorCode


def base() -> bytes:
    return (VECTORS / "valid" / "repeat_n" / "table.bin").read_bytes()


def reseal(b: bytearray) -> bytes:
    b[-4:] = struct.pack("<I", crc32(bytes(b[:-4])))
    return bytes(b)


def err(data: bytes) -> TableError:
    with pytest.raises(TableError) as ei:
        decode(data)
    return ei.value


def test_crc_of_123456789_is_the_check_value():
    assert crc32(b"123456789") == 0xCBF43926


def test_largest_table_size_matches_spec():
    assert computed_length(22, 8, 16, 256) == 13292


def test_error_codes_have_the_spec_values():
    assert (E.E_TRUNCATED, E.E_CRC, E.E_NAME, E.E_STEP_COUNT, E.E_NOT_STEADY, E.E_RESERVED) == (
        1, 6, 13, 26, 27, 28,
    )  # fmt: skip


def test_header_layout_is_little_endian_and_exact():
    t = table_of([(1, [1000, 0]), (2, [0, 500])], max_on=1, repeat=7)
    data = encode(t)
    assert data[:4] == b"SMAT"
    version, hsize, total, tick, pwm, nch, nct, npat, mon, nst = struct.unpack_from(
        "<HHIHHBBBBH", data, 4
    )
    assert (version, hsize, total, tick, pwm) == (1, 32, len(data), 100, 100)
    assert (nch, nct, npat, mon, nst) == (2, 1, 1, 1, 2)
    assert len(data) == 32 + 40 + 2 * 12 + 24 + 2 * 8 + 4
    # pattern record: name, first_step, step_count, repeat, end, reserved
    po = 32 + 40 + 24
    assert data[po : po + 16] == b"p" + b"\0" * 15
    assert struct.unpack_from("<HHHBB", data, po + 16) == (0, 2, 7, 0, 0)
    assert struct.unpack_from("<I", data, len(data) - 4)[0] == crc32(data[:-4])


def test_decode_inverts_encode_on_a_small_table():
    t = table_of([(1, [1000, 0]), (2, [0, 500])])
    d = decode(encode(t))
    assert d.steps == t.steps and d.channels == t.channels and d.coil_types == t.coil_types
    assert d.patterns == t.patterns and d.length == len(encode(t))


def test_crc_is_checked_before_header_fields():
    b = bytearray(base())
    b[12] = 0  # tick 0, CRC not resealed
    assert err(bytes(b)).code == E.E_CRC
    assert err(reseal(b)).code == E.E_TICK


def test_truncation_beats_everything_after_the_magic_checks():
    data = base()
    assert err(data[:35]).location[0] == 35
    assert err(data[:35]).code == E.E_TRUNCATED
    bad_magic = b"XMAT" + data[4:35]
    assert err(bad_magic).code == E.E_TRUNCATED  # fewer than 36 bytes comes first
    assert err(b"XMAT" + data[4:]).code == E.E_MAGIC


def test_total_length_longer_than_bytes_is_truncated_shorter_is_length():
    data = base()
    assert err(data[:-1]).code == E.E_TRUNCATED
    assert err(data + b"\0").code == E.E_LENGTH
    assert err(data + b"\0").offset == 8


def test_duplicate_names_are_checked_after_the_record_fields():
    b = bytearray(base())
    ch = 32 + 40
    b[ch + 24 : ch + 26] = b"X\0"  # channel 2 named like channel 0
    b[ch + 12 + 10] = 5  # channel 1 refers to a missing type: reported first
    e = err(reseal(b))
    assert (e.code, e.channel) == (E.E_COIL_TYPE_REF, 1)
    b[ch + 12 + 10] = 0
    e = err(reseal(b))
    assert (e.code, e.offset, e.channel) == (E.E_NAME, ch + 24, 2)


def test_coil_type_names_need_not_be_unique():
    t = table_of([(1, [1000, 0])], types=[coil_type(), coil_type()], chan_types=[0, 1])
    decode(encode(t))


def test_duty_checks_per_channel_before_channels_on():
    t = table_of([(1, [1000, 1000, 5])], max_on=1, pwm=100)
    e = err(encode(t))
    assert (e.code, e.channel) == (E.E_DUTY_TOO_SMALL, 2)
    t = table_of([(1, [1000, 1000, 0])], max_on=1)
    e = err(encode(t))
    assert (e.code, e.channel, e.step) == (E.E_CHANNELS_ON, -1, 0)


@pytest.mark.parametrize(
    "name,ok",
    [
        (b"A\0\0\0", True),
        (b"a-.+_9\0\0", True),
        (b"\0\0\0\0", False),
        (b"ABCD", False),
        (b"A\0B\0", False),
        (b"A B\0", False),
        (b"\xc3\xa9\0\0", False),
    ],
)
def test_name_fields_follow_spec_2_6(name, ok):
    assert name_ok(name) is ok


def test_canonical_text_matches_the_spec_example_form():
    t = Table(
        tick_us=100,
        pwm_period_ticks=100,
        max_channels_on=4,
        coil_types=[
            coil_type(
                name="BMX100",
                max_on_ticks=100000,
                cooldown_base_ticks=2000,
                cooldown_pm=1000,
                budget_burst_ticks=100000,
                budget_sustain_pm=500,
                heat_cool_q16=655,
                heat_gain_mk=51,
                heat_limit_mk=90000,
                heat_resume_mk=60000,
            )
        ],
        channels=[(n, 0) for n in "ABCDEFGHI"],
        patterns=[Pattern("BF", 0, 1, 0, 0)],
        steps=[(6000, [0, 1000, 0, 0, 0, 1000, 0, 0, 0])],
    )
    d = decode(encode(t))
    lines = canonical_text(d).splitlines()
    assert lines[0] == (
        f"table v1 crc=0x{d.crc:08X} length={d.length} tick_us=100 pwm_period=100 channels=9 "
        "max_on=4"
    )
    assert lines[1] == (
        "type 0 BMX100 max_duty=1000 max_on=100000 cool_base=2000 cool_pm=1000 burst=100000 "
        "sustain=500 cool_q16=655 gain=51 limit=90000 resume=60000"
    )
    assert lines[2] == "channel 0 A type=0"
    assert lines[11] == "pattern 0 BF steps=0+1 repeat=0 end=off"
    assert lines[12] == "step 0 duration=6000 duty=0,1000,0,0,0,1000,0,0,0"
    assert canonical_text(d).endswith("\n") and "\r" not in canonical_text(d)


def test_error_line_format_has_all_five_fields():
    e = TableError(E.E_CRC, offset=608)
    assert e.line() == "E_CRC offset=608 pattern=- step=- channel=- period=-"


@st.composite
def tables(draw):
    nch = draw(st.integers(1, 22))
    nct = draw(st.integers(1, 8))
    pwm = draw(st.integers(1, 200))
    types = [
        coil_type(
            name=draw(st.text("ABCxyz019_-.+", min_size=1, max_size=7)),
            max_duty_pm=1000,
            cooldown_pm=draw(st.integers(0, 65535)),
            max_on_ticks=draw(st.integers(1, 2**32 - 1)),
            heat_gain_mk=draw(st.integers(0, 10**9)),
        )
        for _ in range(nct)
    ]
    names = draw(
        st.lists(
            st.text("ABCxyz019_-.+", min_size=1, max_size=9),
            min_size=nch,
            max_size=nch,
            unique=True,
        )
    )
    nst = draw(st.integers(1, 12))
    steps = [
        (draw(st.integers(1, 1000)) * pwm, [draw(st.sampled_from([0, 1000])) for _ in range(nch)])
        for _ in range(nst)
    ]
    pnames = draw(
        st.lists(
            st.text("abcXYZ_-.+0", min_size=1, max_size=15), min_size=1, max_size=16, unique=True
        )
    )
    pats = []
    for n in pnames:
        first = draw(st.integers(0, nst - 1))
        pats.append(
            Pattern(n, first, draw(st.integers(1, nst - first)), draw(st.integers(0, 65535)), 0)
        )
    return Table(
        tick_us=draw(st.integers(1, 10000)),
        pwm_period_ticks=pwm,
        max_channels_on=nch,
        coil_types=types,
        channels=[(n, draw(st.integers(0, nct - 1))) for n in names],
        patterns=pats,
        steps=steps,
    )


@settings(max_examples=100, deadline=None)
@given(tables())
def test_encode_decode_round_trip(t):
    data = encode(t)
    d = decode(data)
    assert (d.coil_types, d.channels, d.patterns, d.steps) == (
        t.coil_types, t.channels, t.patterns, t.steps,
    )  # fmt: skip
    assert encode(d) == data
    assert canonical_text(d) == canonical_text(decode(encode(d)))


@settings(max_examples=300, deadline=None)
@given(st.data())
def test_any_corrupted_byte_is_rejected(data):
    vec = sorted((VECTORS / "valid").iterdir())
    raw = bytearray((data.draw(st.sampled_from(vec)) / "table.bin").read_bytes())
    i = data.draw(st.integers(0, len(raw) - 1))
    raw[i] ^= data.draw(st.integers(1, 255))
    with pytest.raises(TableError) as ei:
        decode(bytes(raw))
    assert ei.value.code in (
        E.E_CRC, E.E_MAGIC, E.E_VERSION, E.E_HEADER_SIZE, E.E_TRUNCATED, E.E_LENGTH,
    )  # fmt: skip


@settings(max_examples=300, deadline=None)
@given(st.data())
def test_resealed_corruption_never_crashes_the_decoder(data):
    """Any bytes with a matching CRC decode or raise TableError, nothing else."""
    from smadrive.limits import run_check

    vec = sorted((VECTORS / "valid").iterdir())
    raw = bytearray((data.draw(st.sampled_from(vec)) / "table.bin").read_bytes())
    for _ in range(data.draw(st.integers(1, 4))):
        i = data.draw(st.integers(0, len(raw) - 5))
        raw[i] = data.draw(st.integers(0, 255))
    try:
        t = decode(reseal(raw))
    except TableError as e:
        assert e.code != E.OK and e.offset >= 0
        return
    for p in range(len(t.patterns)):
        try:
            run_check(t, p, 20_000)
        except TableError as e:
            assert e.code == E.E_NOT_STEADY


@settings(max_examples=200, deadline=None)
@given(st.binary(min_size=0, max_size=200))
def test_random_bytes_are_rejected_cleanly(blob):
    with pytest.raises(TableError):
        decode(blob)
