"""The yawdamp damper wire messages as ctypes structures (see docs/protocol.md).

Each structure mirrors a `#[repr(C)]` type of `schemas/src/wire.rs` field for field; its
`type_name()` is the Rust `#[type_name(...)]`, which iceoryx2 compares (with size and alignment)
when a port opens a service, so a layout that drifts is refused at once rather than misread.
"""

import ctypes
import struct

#: Version of the wire layout (`schemas::SCHEMA_VERSION`). Hello replies carry it; a command
#: carrying another one is refused.
SCHEMA_VERSION = 3

#: Command and reply kinds (`schemas::wire::kind`).
HELLO = 1
INITIALIZE = 2
STEP = 3
STOP = 4

#: Reply status (`schemas::wire::status`).
STATUS_OK = 0
STATUS_ERROR = 1

#: Bits of `DamperCommand.flags` (`schemas::wire::flags`).
FLAG_JACOBIAN = 1

NAME_LEN = 64
MESSAGE_LEN = 192

#: iceoryx2 file prefix of the project's runs when none is given (`transport::DEFAULT_PREFIX`).
DEFAULT_PREFIX = "yawdamp_"


def service_name(run_id: str, participant: str, direction: str) -> str:
    """`yawdamp/<run-id>/<participant>/cmd` (orchestrator -> participant) or `.../reply`."""
    if direction not in ("cmd", "reply"):
        raise ValueError(f"direction must be 'cmd' or 'reply', not {direction!r}")
    return f"yawdamp/{run_id}/{participant}/{direction}"


class DamperCommand(ctypes.Structure):
    """Orchestrator -> damper, 88 bytes, alignment 8."""

    _fields_ = [
        ("kind", ctypes.c_uint32),
        ("schema_version", ctypes.c_uint32),
        ("step", ctypes.c_uint64),
        ("t_ns", ctypes.c_int64),
        ("dt_ns", ctypes.c_int64),
        ("stroke_start_m", ctypes.c_double),
        ("stroke_end_m", ctypes.c_double),
        ("velocity_start_m_per_s", ctypes.c_double),
        ("velocity_end_m_per_s", ctypes.c_double),
        # bit 0 (JACOBIAN): the orchestrator asks for dforce_dstroke / dforce_dvelocity
        ("flags", ctypes.c_uint32),
        ("_reserved", ctypes.c_uint32),
        # integrity (docs/protocol.md, "Integrity"): set by seal(), checked by intact()
        ("seq", ctypes.c_uint64),
        ("checksum", ctypes.c_uint64),
    ]

    @staticmethod
    def type_name() -> str:
        return "yawdamp::DamperCommand"


class DamperSignals(ctypes.Structure):
    """Outputs of a damper at the end of a step, 88 bytes, alignment 8."""

    _fields_ = [
        ("force_n", ctypes.c_double),
        ("pressure_rebound_pa", ctypes.c_double),
        ("pressure_compression_pa", ctypes.c_double),
        ("pressure_reservoir_pa", ctypes.c_double),
        ("aux_travel_rebound_m", ctypes.c_double),
        ("aux_travel_compression_m", ctypes.c_double),
        ("fsd_flow_rebound_m3_per_s", ctypes.c_double),
        ("fsd_flow_compression_m3_per_s", ctypes.c_double),
        ("piston_stroke_m", ctypes.c_double),
        # Interface Jacobian (asked by flags bit 0); zeros are allowed: the vehicle then holds F.
        ("dforce_dstroke_n_per_m", ctypes.c_double),
        ("dforce_dvelocity_ns_per_m", ctypes.c_double),
        # Oil temperature, degC (0: not modelled, as here).
        ("oil_temperature_c", ctypes.c_double),
    ]

    @staticmethod
    def type_name() -> str:
        return "yawdamp::DamperSignals"


class DamperReply(ctypes.Structure):
    """Damper -> orchestrator, 408 bytes, alignment 8."""

    _fields_ = [
        ("kind", ctypes.c_uint32),
        ("status", ctypes.c_uint32),
        ("step", ctypes.c_uint64),
        ("t_ns", ctypes.c_int64),
        ("schema_version", ctypes.c_uint32),
        ("_reserved", ctypes.c_uint32),
        ("param_digest", ctypes.c_uint64),
        ("implementation", ctypes.c_uint8 * NAME_LEN),
        ("signals", DamperSignals),
        ("message", ctypes.c_uint8 * MESSAGE_LEN),
        ("seq", ctypes.c_uint64),
        ("checksum", ctypes.c_uint64),
    ]

    @staticmethod
    def type_name() -> str:
        return "yawdamp::DamperReply"


def put_str(field, text: str) -> None:
    """Writes `text` NUL-padded into a fixed byte field, cut at a UTF-8 character boundary."""
    data = text.encode("utf-8")
    n = len(field)
    if len(data) > n:
        data = data[:n].decode("utf-8", errors="ignore").encode("utf-8")
    ctypes.memset(ctypes.addressof(field), 0, n)
    ctypes.memmove(ctypes.addressof(field), data, len(data))


def get_str(field) -> str:
    """Reads a NUL-padded UTF-8 byte field."""
    raw = bytes(field)
    end = raw.find(b"\0")
    return raw[: len(raw) if end < 0 else end].decode("utf-8", errors="replace")


def fnv1a64(data: bytes) -> int:
    """FNV-1a 64-bit digest (`schemas::fnv1a64`), the parameter digest of hello."""
    h = 0xCBF29CE484222325
    for b in data:
        h ^= b
        h = (h * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


_FNV_BASIS = 0xCBF29CE484222325
_FNV_PRIME = 0x100000001B3
_MASK = 0xFFFFFFFFFFFFFFFF
_WORDS = struct.Struct("<Q")


def checksum(data: bytes) -> int:
    """The wire checksum (`schemas::wire::checksum`): FNV-1a over little-endian 64-bit words in
    four lanes (word i into lane i mod 4), the lanes then hashed into the offset basis in order."""
    lanes = [_FNV_BASIS] * 4
    for i, (w,) in enumerate(_WORDS.iter_unpack(data)):
        lanes[i & 3] = ((lanes[i & 3] ^ w) * _FNV_PRIME) & _MASK
    h = _FNV_BASIS
    for lane in lanes:
        h = ((h ^ lane) * _FNV_PRIME) & _MASK
    return h



def seal(msg, seq: int) -> None:
    """Sets `seq`, then `checksum` over every byte before it (what the sender does last)."""
    msg.seq = seq
    msg.checksum = checksum(bytes(msg)[: ctypes.sizeof(msg) - 8])


def intact(msg) -> bool:
    """True when `checksum` is the checksum of the bytes before it."""
    return checksum(bytes(msg)[: ctypes.sizeof(msg) - 8]) == msg.checksum


def layout() -> dict:
    """Every structure's size, alignment and field offsets (checked against Rust by the tests)."""
    out = {}
    for t in (DamperCommand, DamperSignals, DamperReply):
        fields = {name: getattr(t, name).offset for name, _ in t._fields_}
        out[t.type_name()] = {"size": ctypes.sizeof(t), "align": ctypes.alignment(t), "fields": fields}
    return out
