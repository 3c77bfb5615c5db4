"""runtime_c/rt/protocol.c: the packet format, its CRC and the receiver's classification, against
the robot side in Python (sim/rt_protocol.py)."""

from __future__ import annotations

import ctypes
import struct
import zlib

import numpy as np
import pytest
from runtime_fixtures import N, RtCommand, RtRx, RtState, rt_lib

from sim import rt_protocol as proto

ACCEPTED, BAD_SIZE, BAD_MAGIC, BAD_VERSION, BAD_TYPE, BAD_CRC, DUPLICATE, OUT_OF_ORDER, STALE = range(9)
WINDOW = 32  # RT_RX_WINDOW: how far behind the newest a state may arrive and not be lost
rng = np.random.default_rng(7)


def _state(seq: int, t_ns: int | None = None) -> bytes:
    r = np.random.default_rng(seq)
    return proto.encode_state(
        seq, seq * 1_000_000 if t_ns is None else t_ns, *r.normal(size=(3, N)), r.normal(size=(2, 6))
    )


def _hello() -> bytes:
    buf = ctypes.create_string_buffer(proto.HELLO_SIZE)
    assert rt_lib().rt_encode_hello(1, 2, buf) == proto.HELLO_SIZE
    assert proto.decode_hello(buf.raw) == 1
    return buf.raw


class Receiver:
    def __init__(self):
        self.lib = rt_lib()
        self.rx = RtRx()
        self.lib.rt_rx_init(ctypes.byref(self.rx))

    def feed(self, packet: bytes) -> int:
        return self.lib.rt_rx_feed(ctypes.byref(self.rx), packet, len(packet))

    @property
    def lost_final(self) -> int:
        """Lost if the stream ended now (the seqs still missing in the window too)."""
        return self.lib.rt_rx_lost_final(ctypes.byref(self.rx))

    def counts(self) -> dict:
        names = ("accepted", "bad_size", "bad_magic", "bad_version", "bad_type", "bad_crc", "dup", "ooo", "stale")
        return dict(zip(names, list(self.rx.count)), lost=self.lost_final)


def test_layout_sizes_match_the_header():
    lib = rt_lib()
    assert ctypes.sizeof(RtRx) == lib.rt_rx_size()
    assert (proto.STATE_SIZE, proto.COMMAND_SIZE, proto.HELLO_SIZE) == (472, 412, 28)


@pytest.mark.parametrize("n", [0, 1, 7, 472, 1000])
def test_crc_is_zlib_crc32(n):
    data = rng.integers(0, 256, n, dtype=np.uint8).tobytes()
    assert rt_lib().rt_crc32(data, n) == zlib.crc32(data)


def test_a_python_state_decodes_field_by_field_in_c():
    r = Receiver()
    q, dq, tau, w = rng.normal(size=N), rng.normal(size=N), rng.normal(size=N), rng.normal(size=(2, 6))
    assert r.feed(proto.encode_state(41, 123_456_789, q, dq, tau, w, t_send_ns=123_999_000, robot_flags=5)) == ACCEPTED
    s = r.rx.last
    assert (s.seq, s.t_sample_ns, s.t_send_ns, s.robot_flags) == (41, 123_456_789, 123_999_000, 5)
    inp = s.input
    for name, want in (("q", q), ("dq", dq), ("tau", tau)):
        np.testing.assert_array_equal(np.array(getattr(inp, name)), want, err_msg=name)
    np.testing.assert_array_equal(np.array([list(inp.wrench[0]), list(inp.wrench[1])]), w, err_msg="wrench")
    assert inp.t == pytest.approx(0.123456789)


def test_c_encodes_what_python_decodes():
    lib = rt_lib()
    c = RtCommand(seq=9, state_seq=8, mode=1, safety_reason=3, ctl_status=-2, t_send_ns=2**40 + 1, t_state_ns=77)
    vals = rng.normal(size=(3, N))
    c.q_cmd[:], c.dq_cmd[:], c.tau_l_hat[:] = vals
    c.internal_force_target, c.internal_force = 45.5, -1.25
    c.grasp_mode, c.grasp_status = 3, 5
    buf = ctypes.create_string_buffer(proto.COMMAND_SIZE)
    assert lib.rt_encode_command(ctypes.byref(c), buf) == proto.COMMAND_SIZE
    d = proto.decode_command(buf.raw)
    assert (d.seq, d.state_seq, d.mode, d.safety_reason, d.ctl_status) == (9, 8, 1, 3, -2)
    assert (d.t_send_ns, d.t_state_ns) == (2**40 + 1, 77)
    for name, want in zip(("q_cmd", "dq_cmd", "tau_l_hat"), vals):
        np.testing.assert_array_equal(getattr(d, name), want, err_msg=name)
    assert (d.internal_force_target, d.internal_force) == (45.5, -1.25)
    assert (d.grasp_mode, d.grasp_status) == (3, 5)
    # and the robot side's own encoder agrees byte for byte with C's
    s = RtState(seq=3, t_sample_ns=5, t_send_ns=6, robot_flags=1)
    s.input.q[:], s.input.dq[:], s.input.tau[:] = vals
    out = ctypes.create_string_buffer(proto.STATE_SIZE)
    assert lib.rt_encode_state(ctypes.byref(s), out) == proto.STATE_SIZE
    assert out.raw == proto.encode_state(3, 5, *vals, np.zeros((2, 6)), t_send_ns=6)


def test_duplicates_out_of_order_gaps_and_stale_states_are_counted_and_dropped():
    r = Receiver()
    assert [r.feed(_state(s)) for s in (1, 2, 2, 1, 5)] == [ACCEPTED, ACCEPTED, DUPLICATE, OUT_OF_ORDER, ACCEPTED]
    assert r.rx.last.seq == 5 and r.lost_final == 2  # 3 and 4 never came (yet: they may still)
    assert r.feed(_state(6, t_ns=5_000_000)) == STALE  # a new seq carrying no newer sample
    assert r.feed(_state(7)) == ACCEPTED and r.lost_final == 2  # the stale one arrived in order
    assert r.feed(_state(7)) == DUPLICATE
    assert r.rx.last.seq == 7
    assert r.counts() == dict(
        accepted=4, bad_size=0, bad_magic=0, bad_version=0, bad_type=0, bad_crc=0, dup=2, ooo=1, stale=1, lost=2
    )


def test_malformed_datagrams_are_counted_by_kind():
    r = Receiver()
    good = bytearray(_state(1))
    flipped = bytearray(good)
    flipped[100] ^= 0x01  # one bit of q

    def resealed(b: bytearray) -> bytes:
        return bytes(b[:-4]) + struct.pack("<I", zlib.crc32(bytes(b[:-4])))

    bad_magic, bad_version, wrong_length = bytearray(good), bytearray(good), bytearray(good)
    bad_magic[0] ^= 0xFF
    bad_version[4] = 2
    wrong_length[8] = 0  # the length field, with a valid CRC
    cases = [
        (b"", BAD_SIZE),
        (bytes(good[:15]), BAD_SIZE),
        (bytes(good[:-1]), BAD_SIZE),
        (bytes(good) + b"\0", BAD_SIZE),
        (resealed(wrong_length), BAD_SIZE),
        (resealed(bad_magic), BAD_MAGIC),
        (resealed(bad_version), BAD_VERSION),
        (_hello(), BAD_TYPE),  # a well-formed packet of another type
        (bytes(flipped), BAD_CRC),
    ]
    for packet, want in cases:
        assert r.feed(packet) == want, (packet[:16], want)
    assert r.rx.have_last == 0  # nothing was accepted
    assert r.feed(bytes(good)) == ACCEPTED
    c = r.counts()
    assert (c["bad_size"], c["bad_magic"], c["bad_version"], c["bad_type"], c["bad_crc"]) == (5, 1, 1, 1, 1)


def test_sequence_numbers_wrap_around():
    r = Receiver()
    assert r.feed(_state(0xFFFFFFFE, t_ns=1)) == ACCEPTED
    assert r.feed(_state(0xFFFFFFFF, t_ns=2)) == ACCEPTED
    assert r.feed(_state(0, t_ns=3)) == ACCEPTED
    assert r.feed(_state(0xFFFFFFFF, t_ns=4)) == OUT_OF_ORDER
    assert r.rx.lost == 0
    assert r.feed(_state(2, t_ns=5)) == ACCEPTED and r.lost_final == 1  # 1 missing, across the wrap
    assert r.feed(_state(1, t_ns=6)) == OUT_OF_ORDER and r.lost_final == 0


def test_python_decoders_reject_what_c_would():
    good = _state(3)
    assert proto.decode_state(good)["seq"] == 3
    for bad in (good[:-1], good[:-4] + b"\0\0\0\0", b"XXXX" + good[4:]):
        with pytest.raises(proto.ProtocolError):
            proto.decode_state(bad)


def test_reordering_within_the_window_is_not_loss():
    """Issue 17, finding 4: each swapped pair counted one lost (and one out of order), so about 21
    swaps in a second tripped link_loss although every state arrived."""
    r = Receiver()
    order = [1]
    for k in range(2, 200, 2):  # every pair swapped: 3 2 5 4 7 6 ...
        order += [k + 1, k]
    order.append(200)
    results = [r.feed(_state(s)) for s in order]
    assert results.count(OUT_OF_ORDER) == 99 and results.count(ACCEPTED) == 101
    assert r.rx.lost == 0 and r.lost_final == 0


def test_a_gap_is_lost_once_it_leaves_the_window_and_a_state_later_than_that_stays_lost():
    r = Receiver()
    for s in [1, 3]:  # 2 is missing
        assert r.feed(_state(s)) == ACCEPTED
    assert (r.rx.lost, r.lost_final) == (0, 1)
    for s in range(4, 2 + WINDOW):  # 2 is still within the window behind the newest
        r.feed(_state(s))
    assert r.rx.lost == 0
    r.feed(_state(2 + WINDOW))  # now 2 is WINDOW behind: out of the window, lost
    assert (r.rx.lost, r.lost_final) == (1, 1)
    assert r.feed(_state(2)) == OUT_OF_ORDER  # too late to count
    assert (r.rx.lost, r.lost_final) == (1, 1)


def test_a_long_gap_counts_every_missing_state():
    r = Receiver()
    r.feed(_state(10))
    r.feed(_state(110))  # 99 missing: those beyond the window at once, the rest as it slides
    assert (r.rx.lost, r.lost_final) == (99 - (WINDOW - 1), 99)
    assert r.feed(_state(100)) == OUT_OF_ORDER  # one of them, late but within the window
    assert r.lost_final == 98
    for s in range(111, 111 + WINDOW):
        r.feed(_state(s))
    assert r.rx.lost == r.lost_final == 98
