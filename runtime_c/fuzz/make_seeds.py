"""Writes the seed inputs of the two fuzz harnesses (the input formats are in their .c files).

    .venv/bin/python runtime_c/fuzz/make_seeds.py OUT_DIR

OUT_DIR/ctl_step/: windows of tests/golden/closed_loop_inputs.npz as raw doubles, perturbed
anchors, special values, parameter changes and life-cycle operations; OUT_DIR/packet/: STATE,
COMMAND and HELLO packets from sim/rt_protocol.py (valid, truncated, corrupted), sequences
(duplicate, out of order, stale, gaps) and encoder inputs. The committed corpus
(runtime_c/fuzz/corpus/) is these seeds plus the long runs' finds, minimised (-merge=1).
"""

from __future__ import annotations

import hashlib
import struct
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from sim import rt_protocol as rp  # noqa: E402

GOLDEN = ROOT / "tests" / "golden" / "closed_loop_inputs.npz"
NU = 54
N_BLOCKS = 26  # ctl_param_info blocks, in order (K_a = 0, B_a = 1, ..., K_obs = 4, Lambda_j = 5, ...)


def _write(folder: Path, data: bytes) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / hashlib.sha1(data).hexdigest()).write_bytes(data)


def _u(d, k: int) -> np.ndarray:
    return np.concatenate([d["q"][k], d["dq"][k], d["tau"][k], d["wrench"][k].ravel()]).astype(float)


def _f64s(values) -> bytes:
    return struct.pack(f"<{len(values)}d", *values)


def ctl_step_seeds(out: Path, d) -> None:
    rng = np.random.default_rng(1)
    n_golden = len(d["t"])
    # golden windows, raw doubles (op 2, n 0xff), 1..8 ticks
    for start in range(0, n_golden - 8, 750):
        for n_ticks in (1, 4, 8):
            b = bytes([(n_ticks - 1) | (((start // 2250) & 3) << 3)])
            for k in range(n_ticks):
                b += bytes([2, 0xFF]) + _f64s(_u(d, start + k))
            _write(out, b)
    # the same in constant mode (head bit 5)
    for start in (0, 3000, 6000):
        _write(out, bytes([0x27]) + b"".join(bytes([2, 0xFF]) + _f64s(_u(d, start + k)) for k in range(8)))
    # perturbed anchors (op 0) then drifting (op 1)
    for anchor in range(4):
        for amp in (2, 6, 10):
            b = bytes([7 | (anchor << 3), 0, amp, amp + 2, amp, amp | (amp << 4)])
            b += rng.integers(0, 256, NU).astype(np.uint8).tobytes()
            for _ in range(7):
                b += bytes([1, amp, 0]) + rng.integers(0, 256, NU).astype(np.uint8).tobytes()
            _write(out, b)
    # special values and values at the bounds (op 3): n = anchor | (count - 1) << 2
    for channel in (0, 3, 13, 14, 27, 28, 41, 42, 44, 47, 53):
        for sel in (0, 1, 2, 3, 4, 5, 8 + 12 * 0, 8 + 12 * 2, 8 + 12 * 4, 8 + 12 * 8):
            b = bytes([1, 0, 8, 8, 8, 0x88]) + bytes(NU)
            b += bytes([3, (channel % 4), 8, 8, 8, 0x88]) + bytes(NU) + bytes([channel, sel])
            _write(out, b)
    # parameter changes: near the defaults (op 1 << 2), special values (2 << 2), raw (3 << 2)
    for block in range(N_BLOCKS):
        for f in (0x00, 0x40, 0x7F, 0x88, 0xC0, 0xFF):
            _write(out, bytes([3, 0x04, 8, 8, 8, 0x88]) + bytes(NU) + bytes([0, block, 0, f, 1]))
        for f in (0, 2, 3, 12, 13, 16, 130, 131):
            _write(out, bytes([3, 0x08, 8, 8, 8, 0x88]) + bytes(NU) + bytes([0, block, 0, f]))
    for block, value in ((7, 2.0), (0, 1e300), (5, 1e-300), (4, 500.0), (14, 1.0), (19, 10000.0), (22, 10000.0)):
        b = bytes([3])
        for _ in range(4):
            b += bytes([0x0C, 8, 8, 8, 0x88]) + bytes(NU) + bytes([0, block, 0, 0]) + _f64s([value])
        _write(out, b)
    # life cycle (op bit 4): reset, release, re-init with the current parameters
    for life in range(4):
        _write(out, bytes([3, 0x10, 8, 8, 8, 0x88]) + bytes(NU) + bytes([life]) + bytes([0x08 | 0x10, 8, 8, 8, 0x88]))
    # time (op bit 7): any double
    _write(out, bytes([1, 0x80, 8, 8, 8, 0x88]) + bytes(NU) + _f64s([float("nan")]))


def _command(seq: int, q, status: int = 0) -> bytes:
    return rp.LAYOUTS["COMMAND"].encode(
        seq, t_send_ns=seq * 1000, t_state_ns=seq * 1000 - 5, state_seq=seq, mode=rp.MODE_RUN, ctl_status=status,
        q_cmd=q, internal_force_target=12.0, internal_force=11.5, grasp_mode=3, grasp_status=1,
    )  # ..., grasp_mode CLAMP, grasp_status ACCEPTED  # fmt: skip


def _hello(seq: int) -> bytes:
    return rp.LAYOUTS["HELLO"].encode(seq, t_send_ns=seq)


def _state(d, k: int, seq: int | None = None, t_ns: int | None = None, **replace) -> bytes:
    vals = {"q": d["q"][k].copy(), "dq": d["dq"][k].copy(), "tau": d["tau"][k].copy(), "wrench": d["wrench"][k].copy()}
    for name, (i, v) in replace.items():
        vals[name].flat[i] = v
    seq = k + 1 if seq is None else seq
    t_ns = int(round(d["t"][k] * 1e9)) + 1_000_000 if t_ns is None else t_ns
    return rp.encode_state(seq, t_ns, vals["q"], vals["dq"], vals["tau"], vals["wrench"])


def packet_seeds(out: Path, d) -> None:
    nan, inf = float("nan"), float("inf")
    # mode 0: one datagram
    singles = [_state(d, k) for k in (0, 1500, 4800, 6600)]
    singles += [
        _state(d, 10, q=(3, nan)),
        _state(d, 10, wrench=(7, -inf)),
        _state(d, 10, tau=(0, 1e308 * 10)),
        _state(d, 10, q=(5, 1.5)),
        _state(d, 10, dq=(2, 40.0)),
        _state(d, 10, seq=0xFFFFFFFF),
        _hello(1),
        _command(7, d["q"][0]),
    ]
    for s in list(singles[:2]):
        singles += [s[:-1], s[:16], s + b"\0", s[:100], bytes([s[0] ^ 1]) + s[1:], s[:4] + b"\x02" + s[5:]]
        singles.append(s[:-4] + struct.pack("<I", struct.unpack_from("<I", s, len(s) - 4)[0] ^ 1))
    for s in singles:
        _write(out, b"\x00" + s)
    # mode 1: sequences, each datagram [control byte][length u16][bytes]

    def seq_input(packets, control=0):
        return b"\x01" + b"".join(bytes([control]) + struct.pack("<H", len(p)) + p for p in packets)

    base = [_state(d, k, seq=k + 1) for k in range(0, 5)]
    _write(out, seq_input(base))
    _write(out, seq_input([base[0], base[0], base[2], base[1], base[4]]))  # duplicate, gap, out of order
    _write(out, seq_input([base[0], _state(d, 1, seq=2, t_ns=1_000_000), base[2]]))  # stale
    _write(out, seq_input([_state(d, 0, seq=0xFFFFFFFE), _state(d, 1, seq=0xFFFFFFFF), _state(d, 2, seq=0)]))  # wrap
    _write(out, seq_input([base[0], _hello(2), _command(3, d["q"][0]), base[1]]))
    # repaired datagrams: header (1), CRC (2), seq (4) and t_sample (8) relative to the last
    for control in (0x03, 0x07, 0x0F, 0x13, 0x1F, 0x02):
        body = bytes(16) + _f64s([0.0, 0.0]) + _f64s(d["q"][0]) + bytes(8)
        p = bytes([control]) + struct.pack("<H", len(body)) + body
        _write(out, b"\x01" + (p + b"\x01\x01") * 3)
    # mode 2: encoders (the fields in order: STATE, a bit to flip, COMMAND, HELLO)
    for k in (0, 4800):
        s = (
            struct.pack("<IQQI", k + 1, 10**9 + k, 10**9 + k + 7, 1)
            + _f64s([0.0])
            + _f64s(np.ravel(np.stack([d["q"][k], d["dq"][k], d["tau"][k]], axis=1)))
            + _f64s(d["wrench"][k].ravel())
        )
        c = struct.pack("<IIIIiQQ", 9, k + 1, 0, 0, 0, 5, 6) + _f64s(np.zeros(44))
        _write(out, b"\x02" + s + struct.pack("<H", 1234) + c + struct.pack("<IQ", 3, 4))


def main() -> None:
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parent / "corpus"
    d = np.load(GOLDEN)
    ctl_step_seeds(out / "ctl_step", d)
    packet_seeds(out / "packet", d)
    for name in ("ctl_step", "packet"):
        files = list((out / name).iterdir())
        print(f"{out / name}: {len(files)} files, {sum(f.stat().st_size for f in files)} bytes")


if __name__ == "__main__":
    main()
