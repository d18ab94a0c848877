"""Write PX4 ULog (.ulg) flight logs.

pyulog only *reads* ULog files (its ``write_ulog`` re-serialises a log it has
read); this module writes the format itself, following the ULog File Format
spec of the PX4 documentation (``docs/en/dev_log/ulog_file_format.md``) and the
way ``pyulog.core`` parses it.

File layout written by :class:`ULogWriter`::

    Header       magic 'ULog' 0x01 0x12 0x35, version 1, start timestamp [us]
    Definitions  'B' flag bits (always the first message, 40 bytes)
                 'F' one format per topic ("name:type field;type[n] field;...")
                 'I' information, 'M' multi information
                 'P' initial parameters, 'Q' default parameters
    Data         'A' subscriptions (topic name, multi_id -> msg_id)
                 'D' samples, 'L'/'C' logged strings, 'P' changed parameters,
                 'I'/'M' late information, 'O' dropouts, 'S' sync markers

Crash safety
------------
* The header, the definitions section and the first subscriptions are built in
  memory, written to a temporary file next to the target, flushed, fsync'ed and
  renamed onto the target path. The target therefore either does not exist or
  starts with a complete, parseable definitions section; a write error at this
  stage (full disk, quota, permission) raises :class:`ULogWriteError` and leaves
  no half-written head behind.
* The file is append-only afterwards. Samples are packed into whole messages in
  a memory buffer that is handed to the OS (``os.write``) at least every
  ``flush_interval`` seconds of wall-clock time (checked on every write, and by
  a background thread while the caller is idle), whenever the buffer exceeds
  ``max_buffer_bytes``, and on :meth:`ULogWriter.close`. Data handed to the OS
  survive ``kill -9`` of the process; pass ``fsync=True`` to also survive a
  power loss (slower).
* Only whole messages are written. If the OS rejects a write half-way (for
  example ``ENOSPC``), the file is truncated back to the last complete flush and
  :class:`ULogWriteError` is raised; the file stays readable up to that flush
  and the writer refuses further writes.

Performance
-----------
Each topic instance gets a precompiled :class:`struct.Struct` that packs the
3-byte message header, the msg_id and all fields in one call, so a sample costs
one ``Struct.pack`` and one ``bytearray`` append (about 2 us per sample in
CPython, i.e. 5 ms per simulated second for 10 topics at 250 Hz).

Threads: the buffer is locked, so several threads may write different topics;
each topic instance should be written from one thread (its timestamp check is
not atomic).
The positional fast path (``writer.write(topic, 0, t_us, (x, y, z, ...))`` or
:meth:`ULogTopic.write`) avoids the keyword handling.
"""

from __future__ import annotations

import operator
import os
import re
import struct
import threading
import time
import weakref
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

__all__ = [
    "ULogWriter",
    "ULogTopic",
    "ULogWriteError",
    "LOG_LEVELS",
    "ULOG_TYPES",
]

#: ULog basic type -> (struct code, size in bytes).
ULOG_TYPES: Mapping[str, tuple[str, int]] = {
    "int8_t": ("b", 1),
    "uint8_t": ("B", 1),
    "int16_t": ("h", 2),
    "uint16_t": ("H", 2),
    "int32_t": ("i", 4),
    "uint32_t": ("I", 4),
    "int64_t": ("q", 8),
    "uint64_t": ("Q", 8),
    "float": ("f", 4),
    "double": ("d", 8),
    "bool": ("?", 1),
    "char": ("c", 1),
}

#: Log level names -> numeric level (Linux kernel levels, as in the ULog spec).
LOG_LEVELS: Mapping[str, int] = {
    "EMERG": 0,
    "EMERGENCY": 0,
    "ALERT": 1,
    "CRIT": 2,
    "CRITICAL": 2,
    "ERR": 3,
    "ERROR": 3,
    "WARNING": 4,
    "WARN": 4,
    "NOTICE": 5,
    "INFO": 6,
    "DEBUG": 7,
}

_HEADER_MAGIC = b"ULog\x01\x12\x35"
_FILE_VERSION = 1
_SYNC_MAGIC = bytes((0x2F, 0x73, 0x13, 0x20, 0x25, 0x0C, 0xBB, 0x12))
_MAX_MSG_SIZE = 0xFFFF  # msg_size is a uint16_t (payload bytes, header excluded)

_MSG_HEADER = struct.Struct("<HB")
_MSG_DATA_HEADER_CODE = "<HBH"  # msg_size, 'D', msg_id
_LOGGING = struct.Struct("<HBBQ")  # msg_size, 'L', log_level, timestamp
_LOGGING_TAGGED = struct.Struct("<HBBHQ")  # msg_size, 'C', log_level, tag, timestamp
_ADD_LOGGED = struct.Struct("<HBBH")  # msg_size, 'A', multi_id, msg_id
_DROPOUT = struct.Struct("<HBH")  # msg_size, 'O', duration [ms]
_SYNC = _MSG_HEADER.pack(len(_SYNC_MAGIC), ord("S")) + _SYNC_MAGIC

_NAME_RE = re.compile(r"^[a-zA-Z0-9_\-/]+$")  # message / info / parameter names
_FIELD_RE = re.compile(r"^[a-zA-Z0-9_]+$")
_TYPE_RE = re.compile(r"^([a-z0-9_]+)(?:\[([0-9]+)\])?$")

_INT_RANGES = {
    "int8_t": (-(2**7), 2**7 - 1),
    "uint8_t": (0, 2**8 - 1),
    "int16_t": (-(2**15), 2**15 - 1),
    "uint16_t": (0, 2**16 - 1),
    "int32_t": (-(2**31), 2**31 - 1),
    "uint32_t": (0, 2**32 - 1),
    "int64_t": (-(2**63), 2**63 - 1),
    "uint64_t": (0, 2**64 - 1),
}


class ULogWriteError(OSError):
    """The log file could not be written.

    Raised for operating-system errors (full disk, quota, permissions, a
    vanished directory) and for writes after such an error. The file on disk
    is left readable up to the last complete flush.

    Parameters
    ----------
    path : str or os.PathLike
        The log file.
    reason : str
        What went wrong, in one line.
    errno : int, optional
        The underlying OS error number, if any.
    """

    def __init__(self, path: str | os.PathLike, reason: str, errno: int | None = None):
        super().__init__(errno, f"{os.fspath(path)}: {reason}")
        self.path = os.fspath(path)
        self.reason = reason

    def __str__(self) -> str:
        return f"{self.path}: {self.reason}"


# --------------------------------------------------------------------------
# schema


class _Field:
    """One field of a topic schema (internal)."""

    __slots__ = ("name", "type", "count", "code", "size", "is_padding", "is_string")

    def __init__(self, name: str, type_: str, count: int):
        self.name = name
        self.type = type_
        self.count = count  # 0 for a scalar, n for type[n]
        base_code, base_size = ULOG_TYPES[type_]
        self.is_padding = name.startswith("_padding")
        self.is_string = type_ == "char" and count > 0
        n = max(count, 1)
        if self.is_string:
            self.code = f"{count}s"
        else:
            self.code = base_code * n
        self.size = base_size * n

    @property
    def n_values(self) -> int:
        """Number of Python values this field takes in a flat value tuple."""
        if self.is_string:
            return 1
        return max(self.count, 1)

    @property
    def format_entry(self) -> str:
        if self.count:
            return f"{self.type}[{self.count}] {self.name};"
        return f"{self.type} {self.name};"

    def default(self) -> list:
        if self.is_string:
            return [b""]
        if self.type == "bool":
            return [False] * self.n_values
        if self.type in ("float", "double"):
            return [0.0] * self.n_values
        if self.type == "char":
            return [b"\x00"]
        return [0] * self.n_values


def _parse_fields(name: str, fields: Iterable) -> list[_Field]:
    """Validate a schema ``[(field_name, type), ...]`` and return its fields.

    A missing ``timestamp`` field is inserted first; a present one must be the
    first field and of type ``uint64_t``.
    """
    out: list[_Field] = []
    seen: set[str] = set()
    for item in fields:
        try:
            field_name, type_str = item
        except (TypeError, ValueError):
            raise ValueError(
                f"topic {name!r}: a field must be a (name, type) pair, got {item!r}"
            ) from None
        if not isinstance(field_name, str) or not _FIELD_RE.match(field_name):
            raise ValueError(f"topic {name!r}: invalid field name {field_name!r}")
        if field_name in seen:
            raise ValueError(f"topic {name!r}: duplicate field {field_name!r}")
        seen.add(field_name)
        m = _TYPE_RE.match(str(type_str).strip().replace(" ", ""))
        if not m or m.group(1) not in ULOG_TYPES:
            raise ValueError(
                f"topic {name!r}, field {field_name!r}: unsupported type {type_str!r} "
                f"(use one of {', '.join(ULOG_TYPES)}, optionally with [n])"
            )
        count = int(m.group(2)) if m.group(2) is not None else 0
        if m.group(2) is not None and count < 1:
            raise ValueError(f"topic {name!r}, field {field_name!r}: array length must be >= 1")
        out.append(_Field(field_name, m.group(1), count))
    ts = [i for i, f in enumerate(out) if f.name == "timestamp"]
    if not ts:
        out.insert(0, _Field("timestamp", "uint64_t", 0))
    elif ts[0] != 0 or out[0].type != "uint64_t" or out[0].count:
        raise ValueError(
            f"topic {name!r}: 'timestamp' must be the first field and of type uint64_t"
        )
    if len(out) < 2:
        raise ValueError(f"topic {name!r}: needs at least one field besides timestamp")
    return out


class _Format:
    """A message format ('F'), shared by all instances of a topic (internal)."""

    def __init__(self, name: str, fields: list[_Field]):
        self.name = name
        self.fields = fields
        self.spec = tuple((f.name, f.type, f.count) for f in fields)
        # Trailing padding is declared in the format but not written (ULog spec;
        # pyulog strips trailing _padding fields and rejects longer samples).
        written = list(fields)
        while written and written[-1].is_padding:
            written.pop()
        self.written = written
        self.payload_size = 2 + sum(f.size for f in written)  # msg_id + fields
        if self.payload_size > _MAX_MSG_SIZE:
            raise ValueError(f"topic {name!r}: sample size {self.payload_size} B exceeds 65535 B")
        text = name + ":" + "".join(f.format_entry for f in fields)
        self.format_message = _message(ord("F"), text.encode("ascii"), f"format of {name!r}")
        # value slots for keyword packing (timestamp excluded: it is passed separately)
        self.slots: dict[str, int | slice] = {}
        self.defaults: list = []
        self.user_fields: list[_Field] = []
        for f in written[1:]:
            start = len(self.defaults)
            self.defaults.extend(f.default())
            if f.is_padding:
                continue
            self.user_fields.append(f)
            if f.count and not f.is_string:
                self.slots[f.name] = slice(start, start + f.count)
            else:
                self.slots[f.name] = start
        self.n_values = len(self.defaults)
        self.string_slots = [self.slots[f.name] for f in self.user_fields if f.is_string]
        self.code = "<" + "".join(f.code for f in written)
        self.has_inner_padding = any(f.is_padding for f in written)


class ULogTopic:
    """A subscribed topic instance of a :class:`ULogWriter` (one msg_id).

    Returned by :meth:`ULogWriter.add_topic`. Use it as the ``topic`` argument
    of :meth:`ULogWriter.write`, or call :meth:`write` on it directly.

    Attributes
    ----------
    name : str
        PX4 topic (message format) name, e.g. ``"vehicle_local_position"``.
    multi_id : int
        Instance number (0 for the first instance).
    msg_id : int
        ULog message id of this subscription.
    field_names : tuple of str
        Field names in schema order, timestamp first, padding excluded.
    """

    __slots__ = (
        "name",
        "multi_id",
        "msg_id",
        "field_names",
        "_fmt",
        "_struct",
        "_size",
        "_writer_ref",
        "_last_ts",
        "_flat",
        "__weakref__",
    )

    def __init__(self, writer: "ULogWriter", fmt: _Format, multi_id: int, msg_id: int):
        self.name = fmt.name
        self.multi_id = multi_id
        self.msg_id = msg_id
        self.field_names = tuple(f.name for f in fmt.fields if not f.is_padding)
        self._fmt = fmt
        self._struct = struct.Struct(_MSG_DATA_HEADER_CODE + fmt.code[1:])
        self._size = fmt.payload_size
        self._writer_ref = weakref.ref(writer)
        self._last_ts = 0
        # a flat sequence of n_values is packed as given (no padding inside, no strings to encode)
        self._flat = fmt.n_values if not (fmt.has_inner_padding or fmt.string_slots) else -1

    @property
    def n_values(self) -> int:
        """Number of values of a flat sample tuple (timestamp excluded, arrays flattened)."""
        return self._fmt.n_values

    def __repr__(self) -> str:
        return f"ULogTopic({self.name!r}, multi_id={self.multi_id}, msg_id={self.msg_id})"

    def write(self, timestamp_us: int, values: Any = None, /, **fields: Any) -> None:
        """Write one sample of this topic; see :meth:`ULogWriter.write`."""
        writer = self._writer_ref()
        if writer is None:
            raise ULogWriteError("<closed writer>", "the writer of this topic no longer exists")
        cls = values.__class__
        if (cls is tuple or cls is list) and not fields and len(values) == self._flat:
            # the node's per-step samples: what ULogWriter.write does with them, without its
            # keyword dictionary and value mapping (a few microseconds of each of a control step's writes)
            writer._pack_emit(self, writer._check_sample(self, timestamp_us), values)
            return
        writer.write(self, self.multi_id, timestamp_us, values, **fields)

    # -- packing ---------------------------------------------------------

    def _values(self, values: Any, fields: dict) -> Sequence:
        fmt = self._fmt
        if values is not None:
            if isinstance(values, Mapping):
                if fields:
                    merged = dict(values)
                    merged.update(fields)
                    fields = merged
                else:
                    fields = values  # only read below
            else:
                vals = values if isinstance(values, (list, tuple)) else list(values)
                if fields:
                    raise TypeError(f"{self.name}: give values either as a sequence or as fields, not both")
                if len(vals) == fmt.n_values:
                    if fmt.has_inner_padding:
                        return self._expand(vals, flat=True)
                    return vals
                if len(vals) == len(fmt.user_fields):
                    return self._expand(vals, flat=False)
                raise ValueError(
                    f"{self.name}: expected {fmt.n_values} flat values (or one per field: "
                    f"{', '.join(f.name for f in fmt.user_fields)}), got {len(vals)}"
                )
        vals = fmt.defaults.copy()
        slots = fmt.slots
        for key, v in fields.items():
            try:
                slot = slots[key]
            except KeyError:
                if key == "timestamp":
                    raise TypeError(
                        f"{self.name}: pass the timestamp as the timestamp_us argument, not as a field"
                    ) from None
                raise KeyError(
                    f"{self.name}: no field {key!r} (fields: {', '.join(slots)})"
                ) from None
            if slot.__class__ is int:
                vals[slot] = v
            else:
                n = slot.stop - slot.start
                if len(v) != n:
                    raise ValueError(f"{self.name}.{key}: expected {n} values, got {len(v)}")
                vals[slot] = v
        return vals

    def _expand(self, vals: Sequence, flat: bool) -> list:
        """Map user values (flat, or one item per field) onto struct slots."""
        fmt = self._fmt
        out = fmt.defaults.copy()
        it = iter(vals)
        for f in fmt.user_fields:
            slot = fmt.slots[f.name]
            if slot.__class__ is int:
                out[slot] = next(it)
            elif flat:
                for i in range(slot.start, slot.stop):
                    out[i] = next(it)
            else:
                v = next(it)
                if len(v) != slot.stop - slot.start:
                    raise ValueError(
                        f"{self.name}.{f.name}: expected {slot.stop - slot.start} values, got {len(v)}"
                    )
                out[slot] = v
        return out

    def _explain_pack_error(self, vals: Sequence, error: Exception) -> str:
        """Find the field whose value could not be packed (slow path, errors only)."""
        fmt = self._fmt
        pos = 0
        for f in fmt.written[1:]:
            n = f.n_values
            chunk = list(vals[pos : pos + n])
            try:
                struct.pack("<" + f.code, *chunk)
            except (struct.error, TypeError, OverflowError) as e:
                return f"{self.name}.{f.name} ({f.format_entry[:-1]}): {e}; got {chunk if n > 1 else chunk[0]!r}"
            pos += n
        return f"{self.name}: {error}"


def _message(msg_type: int, payload: bytes, what: str) -> bytes:
    """Frame a payload with the 3-byte ULog message header."""
    if len(payload) > _MAX_MSG_SIZE:
        raise ValueError(f"{what}: message of {len(payload)} B exceeds the ULog limit of 65535 B")
    return _MSG_HEADER.pack(len(payload), msg_type) + payload


def _key_value(type_str: str, key: str, value: Any, what: str) -> bytes:
    """Payload of an 'I'/'P'/'M'/'Q' message: key_len, "type key", value."""
    key_bytes = f"{type_str} {key}".encode("ascii")
    if len(key_bytes) > 255:
        raise ValueError(f"{what}: key {key!r} too long ({len(key_bytes)} > 255 B with its type)")
    return bytes((len(key_bytes),)) + key_bytes + value


def _encode_value(key: str, value: Any, type_str: str | None, what: str) -> tuple[str, bytes]:
    """Encode an info/parameter value; returns (ULog type string, value bytes)."""
    if type_str is None:
        if isinstance(value, str):
            raw = value.encode("utf-8")
            return f"char[{len(raw)}]", raw
        if isinstance(value, (bytes, bytearray)):
            return f"uint8_t[{len(value)}]", bytes(value)
        if isinstance(value, bool):
            return "bool", struct.pack("<?", value)
        try:
            ivalue = operator.index(value)
        except TypeError:
            ivalue = None
        if ivalue is not None:
            for candidate in ("int32_t", "uint32_t", "int64_t", "uint64_t"):
                lo, hi = _INT_RANGES[candidate]
                if lo <= ivalue <= hi:
                    return candidate, struct.pack("<" + ULOG_TYPES[candidate][0], ivalue)
            raise ValueError(f"{what} {key!r}: integer {value!r} does not fit in 64 bits")
        if isinstance(value, float) or hasattr(value, "__float__"):
            return "double", struct.pack("<d", float(value))
        raise TypeError(f"{what} {key!r}: cannot encode value of type {type(value).__name__}")
    m = _TYPE_RE.match(type_str.replace(" ", ""))
    if not m or m.group(1) not in ULOG_TYPES:
        raise ValueError(f"{what} {key!r}: unsupported type {type_str!r}")
    base, count = m.group(1), m.group(2)
    if base == "char" and count is not None:
        raw = value.encode("utf-8") if isinstance(value, str) else bytes(value)
        return f"char[{len(raw)}]", raw
    code, _ = ULOG_TYPES[base]
    try:
        if count is not None:
            vals = list(value)
            return f"{base}[{len(vals)}]", struct.pack("<" + code * len(vals), *vals)
        if base in _INT_RANGES:
            value = operator.index(value)
        return base, struct.pack("<" + code, value)
    except (struct.error, TypeError) as e:
        raise ValueError(f"{what} {key!r}: value {value!r} does not fit {type_str}: {e}") from None


# --------------------------------------------------------------------------
# output sink (shared with the background flusher and the finaliser)


class _Sink:
    """Owns the file descriptor and the message buffer (internal).

    Kept separate from :class:`ULogWriter` so that the background flush thread
    and the garbage-collection finaliser can reach it without keeping the
    writer alive.
    """

    def __init__(self, path: Path, flush_interval: float, fsync: bool, max_buffer: int):
        self.path = path
        self.fd: int | None = None
        self.size = 0  # bytes of complete messages on disk
        self.buf = bytearray()
        self.lock = threading.Lock()
        self.flush_interval = flush_interval
        self.fsync = fsync
        self.max_buffer = max_buffer
        self.last_flush = time.monotonic()
        self.error: ULogWriteError | None = None
        self.stop = threading.Event()
        self.thread: threading.Thread | None = None

    def open_with_head(self, head: bytes) -> None:
        """Write the definitions atomically: temp file, fsync, rename."""
        target = self.path
        tmp = target.with_name(f".{target.name}.{os.getpid()}.{id(self):x}.part")
        fd = None
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_APPEND, 0o644)
            self._write_all(fd, head)
            os.fsync(fd)
            os.replace(tmp, target)
        except OSError as e:
            if fd is not None:
                try:
                    os.close(fd)
                except OSError:
                    pass
            try:
                os.unlink(tmp)
            except OSError:
                pass
            raise ULogWriteError(
                target, f"could not write the ULog definitions section: {e.strerror or e}", e.errno
            ) from e
        self.fd = fd
        self.size = len(head)
        self.last_flush = time.monotonic()
        try:  # make the rename durable; not fatal where unsupported
            dfd = os.open(target.parent, os.O_RDONLY)
            try:
                os.fsync(dfd)
            finally:
                os.close(dfd)
        except OSError:
            pass

    @staticmethod
    def _write_all(fd: int, data: bytes | bytearray) -> None:
        view = memoryview(data)
        while view:
            n = os.write(fd, view)
            if n <= 0:  # pragma: no cover - os.write raises instead
                raise OSError(0, "write returned 0 bytes")
            view = view[n:]

    def flush_locked(self, sync_marker: bool = True) -> None:
        """Hand the buffer to the OS; caller holds ``lock``."""
        if self.error is not None:
            raise self.error
        self.last_flush = time.monotonic()
        if not self.buf or self.fd is None:
            return
        if sync_marker:
            self.buf += _SYNC
        data = self.buf
        try:
            self._write_all(self.fd, data)
            if self.fsync:
                os.fsync(self.fd)
        except OSError as e:
            try:  # drop a half-written message: keep the file parseable
                os.ftruncate(self.fd, self.size)
            except OSError:
                pass
            self.error = ULogWriteError(
                self.path,
                f"could not append {len(data)} B of log data (file kept up to byte "
                f"{self.size}): {e.strerror or e}",
                e.errno,
            )
            self.buf = bytearray()
            raise self.error from e
        self.size += len(data)
        self.buf = bytearray()

    def flush_if_due(self) -> None:
        with self.lock:
            if self.buf and time.monotonic() - self.last_flush >= self.flush_interval:
                try:
                    self.flush_locked()
                except ULogWriteError:
                    pass  # kept in self.error; raised on the caller's next call

    def run_flusher(self) -> None:
        period = max(self.flush_interval / 2.0, 0.005)
        while not self.stop.wait(period):
            self.flush_if_due()

    def close(self) -> None:
        """Stop the flusher, flush, fsync and close. Raises the first write error."""
        self.stop.set()
        thread, self.thread = self.thread, None
        if thread is not None and thread is not threading.current_thread():
            thread.join()
        with self.lock:
            fd = self.fd
            if fd is None:
                if self.error is not None:
                    raise self.error
                return
            try:
                if self.error is None:
                    self.flush_locked()
                    os.fsync(fd)
            except ULogWriteError:
                pass  # stored in self.error
            except OSError as e:
                self.error = ULogWriteError(
                    self.path, f"could not finish the log: {e.strerror or e}", e.errno
                )
            finally:
                self.fd = None
                try:
                    os.close(fd)
                except OSError:
                    pass
            if self.error is not None:
                raise self.error


def _finalize_sink(sink: _Sink) -> None:
    try:
        sink.close()
    except OSError:
        pass


# --------------------------------------------------------------------------
# writer


class ULogWriter:
    """Write a PX4 ULog file.

    Configure topics, information and parameters, then write samples. The
    definitions section is written on :meth:`start`, which is called
    implicitly by the first :meth:`write` or :meth:`log`. New topic *formats*
    must be added before that; further *instances* of known formats
    (``multi_id``) and information, parameter changes and log messages may be
    added at any time.

    Parameters
    ----------
    path : str or os.PathLike
        Output file (``.ulg``). An existing file is replaced when the
        definitions are written (atomically).
    start_timestamp_us : int, default 0
        Timestamp of the log start [us], in the same time base as the samples'
        timestamps (PX4: time since boot).
    flush_interval : float, default 0.2
        Longest wall-clock time [s] that written samples stay in memory before
        they are handed to the OS. Must be > 0.
    fsync : bool, default False
        Also ``fsync`` on every flush (survives power loss; slower). The file
        is always fsync'ed when the definitions are written and on close.
    background_flush : bool, default True
        Run a daemon thread that flushes the buffer when the caller stops
        writing, so that data older than ``flush_interval`` reach the OS even
        if the process then hangs or is killed.
    max_buffer_bytes : int, default 1 MiB
        Flush as soon as the buffer holds this many bytes.

    Examples
    --------
    >>> with ULogWriter("flight.ulg", start_timestamp_us=0) as w:   # doctest: +SKIP
    ...     w.add_info("sys_name", "px4-smc fake vehicle")
    ...     w.add_parameter("MPC_XY_P", 0.95)
    ...     lpos = w.add_topic("vehicle_local_position",
    ...                        [("x", "float"), ("y", "float"), ("z", "float")])
    ...     w.write("vehicle_local_position", 0, 1000, x=1.0, y=2.0, z=-3.0)
    ...     lpos.write(2000, (1.0, 2.0, -3.1))
    ...     w.log("INFO", "[commander] Takeoff detected", 2000)
    """

    def __init__(
        self,
        path: str | os.PathLike,
        start_timestamp_us: int = 0,
        *,
        flush_interval: float = 0.2,
        fsync: bool = False,
        background_flush: bool = True,
        max_buffer_bytes: int = 1 << 20,
    ):
        if not flush_interval > 0:
            raise ValueError("flush_interval must be > 0 s")
        self.path = Path(path)
        self.start_timestamp_us = operator.index(start_timestamp_us)
        if not 0 <= self.start_timestamp_us < 2**64:
            raise ValueError("start_timestamp_us must fit in a uint64")
        self._background = background_flush
        self._sink = _Sink(self.path, float(flush_interval), bool(fsync), int(max_buffer_bytes))
        self._finalizer = weakref.finalize(self, _finalize_sink, self._sink)
        self._formats: dict[str, _Format] = {}
        self._topics: dict[tuple[str, int], ULogTopic] = {}
        self._info_keys: set[str] = set()
        self._definitions: list[bytes] = []  # I, M, P, Q messages before start
        self._has_defaults = False
        self._next_msg_id = 0
        self._started = False
        self._closed = False

    # -- context manager ---------------------------------------------------

    def __enter__(self) -> "ULogWriter":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close()

    @property
    def started(self) -> bool:
        """True once the definitions section has been written."""
        return self._started

    @property
    def closed(self) -> bool:
        """True after :meth:`close`."""
        return self._closed

    @property
    def topics(self) -> tuple[ULogTopic, ...]:
        """All subscribed topic instances, in msg_id order."""
        return tuple(sorted(self._topics.values(), key=lambda t: t.msg_id))

    # -- definitions -------------------------------------------------------

    def add_topic(
        self, name: str, fields: Iterable[tuple[str, str]], multi_id: int = 0
    ) -> ULogTopic:
        """Declare a topic instance and return its handle.

        Parameters
        ----------
        name : str
            PX4 topic / message name (``[a-zA-Z0-9_-/]``).
        fields : iterable of (str, str)
            ``(field_name, type)`` pairs in struct order. Types are the ULog
            basic types (``uint64_t``, ``int32_t``, ``uint8_t``, ``bool``,
            ``float``, ``double``, ... and ``char``) optionally with a fixed
            array length, e.g. ``"float[4]"``. ``timestamp`` (``uint64_t``,
            microseconds) is added as the first field if absent. Fields whose
            name starts with ``_padding`` are declared but always zero; trailing
            padding is not written, as in PX4.
        multi_id : int, default 0
            Instance number (0..255). Every instance of a name must use the
            same fields.

        Returns
        -------
        ULogTopic
            The subscription handle.

        Raises
        ------
        ValueError
            Invalid schema, a different schema for a known name, a duplicate
            instance, or a new format after :meth:`start`.
        """
        self._check_open()
        if not isinstance(name, str) or not _NAME_RE.match(name) or name in ULOG_TYPES:
            raise ValueError(f"invalid topic name {name!r}")
        multi_id = operator.index(multi_id)
        if not 0 <= multi_id <= 255:
            raise ValueError(f"topic {name!r}: multi_id must be in 0..255, got {multi_id}")
        parsed = _parse_fields(name, fields)
        fmt = self._formats.get(name)
        if fmt is None:
            if self._started:
                raise ValueError(
                    f"topic {name!r}: new formats must be added before the first write/log "
                    "(the ULog definitions section is already written)"
                )
            fmt = _Format(name, parsed)
            self._formats[name] = fmt
        elif fmt.spec != tuple((f.name, f.type, f.count) for f in parsed):
            raise ValueError(f"topic {name!r}: already defined with different fields")
        if (name, multi_id) in self._topics:
            raise ValueError(f"topic {name!r} multi_id {multi_id} is already subscribed")
        if self._next_msg_id > 0xFFFF:
            raise ValueError("too many subscriptions (msg_id is a uint16)")
        topic = ULogTopic(self, fmt, multi_id, self._next_msg_id)
        self._next_msg_id += 1
        self._topics[(name, multi_id)] = topic
        if self._started:
            self._emit(self._add_logged_message(topic))
        return topic

    def add_info(self, key: str, value: Any, type: str | None = None) -> None:
        """Add an information message ('I'), e.g. ``sys_name``, ``ver_hw``.

        Parameters
        ----------
        key : str
            Information key (``[a-zA-Z0-9_-/]``), unique in the log.
        value : str, bytes, int or float
            The value. ``str`` is stored as ``char[len]``, ``bytes`` as
            ``uint8_t[len]``, ``int`` as the smallest of ``int32_t``,
            ``uint32_t``, ``int64_t``, ``uint64_t`` that fits, ``float`` as
            ``double``.
        type : str, optional
            Explicit ULog type, e.g. ``"uint32_t"`` for ``ver_sw_release``
            or ``"int32_t"`` for ``time_ref_utc``.

        Notes
        -----
        Before :meth:`start` the message goes into the definitions section,
        afterwards into the data section (both allowed by the spec).
        """
        self._check_open()
        self._check_key(key, "info")
        if key in self._info_keys:
            raise ValueError(f"info {key!r} already added (info keys must be unique)")
        type_str, raw = _encode_value(key, value, type, "info")
        msg = _message(ord("I"), _key_value(type_str, key, raw, f"info {key!r}"), f"info {key!r}")
        self._info_keys.add(key)
        self._definition_or_data(msg)

    def add_info_multiple(self, key: str, value: str | bytes | Sequence[str | bytes]) -> None:
        """Add one multi-information value ('M'), split into continued parts.

        Parameters
        ----------
        key : str
            Key; may repeat (each call adds one more value for the key).
        value : str, bytes or sequence of str/bytes
            The value, or its parts. Parts longer than one message are split;
            the first part has ``is_continued = 0``, the rest 1.
        """
        self._check_open()
        self._check_key(key, "info_multiple")
        parts = [value] if isinstance(value, (str, bytes, bytearray)) else list(value)
        if not parts:
            raise ValueError(f"info_multiple {key!r}: no value")
        is_text = isinstance(parts[0], str)
        chunks: list[bytes] = []
        for part in parts:
            if is_text != isinstance(part, str):
                raise TypeError(f"info_multiple {key!r}: parts must be all str or all bytes")
            raw = part.encode("utf-8") if is_text else bytes(part)
            limit = _MAX_MSG_SIZE - 2 - len(key) - 24
            if len(raw) <= limit:
                chunks.append(raw)
            elif is_text:
                # split on character boundaries so every part decodes
                text = part
                while text:
                    n = len(text[: limit // 4 or 1])
                    piece, text = text[:n], text[n:]
                    chunks.append(piece.encode("utf-8"))
            else:
                chunks.extend(raw[i : i + limit] for i in range(0, len(raw), limit))
        for i, raw in enumerate(chunks):
            type_str = f"char[{len(raw)}]" if is_text else f"uint8_t[{len(raw)}]"
            payload = bytes((1 if i else 0,)) + _key_value(type_str, key, raw, f"info_multiple {key!r}")
            self._definition_or_data(_message(ord("M"), payload, f"info_multiple {key!r}"))

    def add_parameter(self, name: str, value: int | float, type: str | None = None) -> None:
        """Add a parameter value ('P').

        Parameters
        ----------
        name : str
            PX4 parameter name, e.g. ``"MC_ROLL_P"``.
        value : int or float
            ``int`` is stored as ``int32_t``, ``float`` as ``float`` (the only
            two parameter types of the spec).
        type : {"int32_t", "float"}, optional
            Force the type (e.g. ``"float"`` for a float parameter given as 1).

        Notes
        -----
        Before :meth:`start` this is the initial value; afterwards it is a
        parameter change, logged at this point of the data stream (pyulog
        reports it in ``changed_parameters`` with the last sample timestamp).
        """
        self._check_open()
        self._check_key(name, "parameter")
        self._definition_or_data(_message(ord("P"), self._param_payload(name, value, type), f"parameter {name!r}"))

    def add_default_parameter(
        self, name: str, value: int | float, default_types: int = 1, type: str | None = None
    ) -> None:
        """Add a default parameter value ('Q').

        Parameters
        ----------
        name : str
            Parameter name.
        value : int or float
            Default value (types as in :meth:`add_parameter`).
        default_types : int, default 1
            Bit field: ``1 << 0`` system default, ``1 << 1`` default of the
            current configuration (airframe).
        type : {"int32_t", "float"}, optional
            Force the type.
        """
        self._check_open()
        self._check_key(name, "parameter")
        if not 1 <= operator.index(default_types) <= 3:
            raise ValueError("default_types must be 1, 2 or 3")
        payload = bytes((default_types,)) + self._param_payload(name, value, type)
        if not self._started:
            self._has_defaults = True
        self._definition_or_data(_message(ord("Q"), payload, f"default parameter {name!r}"))

    @staticmethod
    def _param_payload(name: str, value: Any, type_str: str | None) -> bytes:
        if isinstance(value, bool):
            value = int(value)
        if type_str is None:
            try:
                value = operator.index(value)
                type_str = "int32_t"
            except TypeError:
                type_str = "float"
        if type_str == "int32_t":
            value = operator.index(value)
            lo, hi = _INT_RANGES["int32_t"]
            if not lo <= value <= hi:
                raise ValueError(f"parameter {name!r}: {value} does not fit in int32_t")
            raw = struct.pack("<i", value)
        elif type_str == "float":
            raw = struct.pack("<f", float(value))
        else:
            raise ValueError(f"parameter {name!r}: type must be 'int32_t' or 'float', got {type_str!r}")
        return _key_value(type_str, name, raw, f"parameter {name!r}")

    def _check_key(self, key: str, what: str) -> None:
        if not isinstance(key, str) or not _NAME_RE.match(key):
            raise ValueError(f"invalid {what} name {key!r}")

    def _definition_or_data(self, msg: bytes) -> None:
        if self._started:
            self._emit(msg)
        else:
            self._definitions.append(msg)

    def _add_logged_message(self, topic: ULogTopic) -> bytes:
        name = topic.name.encode("ascii")
        return _ADD_LOGGED.pack(3 + len(name), ord("A"), topic.multi_id, topic.msg_id) + name

    # -- lifecycle ---------------------------------------------------------

    def start(self) -> None:
        """Write and flush the header and definitions section.

        Called implicitly by the first :meth:`write` or :meth:`log`.
        Idempotent.

        Raises
        ------
        ULogWriteError
            If the file cannot be created or written; no partial file is left
            at ``path``.
        """
        if self._started:
            return
        self._check_open()
        compat = bytes((1 if self._has_defaults else 0,)) + bytes(7)
        flag_bits = compat + bytes(8) + struct.pack("<QQQ", 0, 0, 0)
        parts = [
            _HEADER_MAGIC,
            bytes((_FILE_VERSION,)),
            struct.pack("<Q", self.start_timestamp_us),
            _message(ord("B"), flag_bits, "flag bits"),
        ]
        parts.extend(fmt.format_message for fmt in self._formats.values())
        parts.extend(self._definitions)
        parts.extend(self._add_logged_message(t) for t in self.topics)
        self._sink.open_with_head(b"".join(parts))
        self._definitions = []
        self._started = True
        if self._background:
            thread = threading.Thread(
                target=self._sink.run_flusher, name=f"ulog-flush:{self.path.name}", daemon=True
            )
            self._sink.thread = thread
            thread.start()

    def flush(self) -> None:
        """Hand all buffered messages to the OS now.

        Raises
        ------
        ULogWriteError
            On an OS write error (the file is kept up to the last good flush).
        """
        self._check_open()
        if not self._started:
            self.start()
        with self._sink.lock:
            self._sink.flush_locked()

    def close(self) -> None:
        """Write the definitions if not yet done, flush, fsync and close.

        Idempotent. Raises :class:`ULogWriteError` if data could not be
        written (the file is then readable up to the last good flush).
        """
        if self._closed:
            return
        try:
            if not self._started:
                self.start()
        finally:
            self._closed = True
            self._finalizer.detach()
            self._sink.close()

    def _check_open(self) -> None:
        if self._closed:
            raise ValueError(f"{self.path}: the ULog writer is closed")
        if self._sink.error is not None:
            raise self._sink.error

    # -- data --------------------------------------------------------------

    def _emit(self, msg: bytes) -> None:
        sink = self._sink
        with sink.lock:
            if sink.error is not None:
                raise sink.error
            sink.buf += msg
            if (
                len(sink.buf) >= sink.max_buffer
                or time.monotonic() - sink.last_flush >= sink.flush_interval
            ):
                sink.flush_locked()

    def write(
        self,
        topic: str | ULogTopic,
        multi_id: int,
        timestamp_us: int,
        values: Any = None,
        /,
        **fields: Any,
    ) -> None:
        """Write one sample ('D').

        Parameters
        ----------
        topic : str or ULogTopic
            Topic name, or the handle returned by :meth:`add_topic`.
        multi_id : int
            Instance number (ignored when ``topic`` is a handle).
        timestamp_us : int
            Sample timestamp [us], same time base as ``start_timestamp_us``;
            must not decrease within one topic instance.
        values : mapping or sequence, optional
            Either a mapping ``{field: value}`` (arrays as sequences), or a
            sequence with all values in schema order (timestamp excluded),
            flattened (``x, y, z, q0, q1, q2, q3``) or one item per field
            (``x, y, z, (q0, q1, q2, q3)``).
        **fields
            Field values by name. Fields not given are written as 0/False.

        Raises
        ------
        KeyError
            Unknown topic or field.
        ValueError, TypeError
            Decreasing timestamp, wrong array length, a value that does not fit
            its type.
        ULogWriteError
            On an OS write error.
        """
        if topic.__class__ is ULogTopic:
            t = topic
            if t._writer_ref() is not self:
                raise ValueError(f"{t!r} belongs to another writer")
        else:
            try:
                t = self._topics[(topic, multi_id)]
            except KeyError:
                raise KeyError(
                    f"topic {topic!r} multi_id {multi_id} was not added (call add_topic first)"
                ) from None
        ts = self._check_sample(t, timestamp_us)
        if values is None and not fields:
            vals = t._fmt.defaults
        else:
            vals = t._values(values, fields)
        if t._fmt.string_slots:
            vals = list(vals)
            for i in t._fmt.string_slots:
                if isinstance(vals[i], str):
                    vals[i] = vals[i].encode("utf-8")
        self._pack_emit(t, ts, vals)

    def _check_sample(self, t: ULogTopic, timestamp_us: int) -> int:
        """Start the log if not yet started; the sample's timestamp (us) after checking it against ``t``'s last."""
        if not self._started:
            self.start()
        elif self._closed:
            raise ValueError(f"{self.path}: the ULog writer is closed")
        ts = operator.index(timestamp_us)
        if ts < t._last_ts:
            raise ValueError(
                f"{t.name}[{t.multi_id}]: timestamp {ts} us is before the previous one "
                f"({t._last_ts} us); ULog timestamps must not decrease"
            )
        return ts

    def _pack_emit(self, t: ULogTopic, ts: int, vals: Sequence) -> None:
        """Pack one sample of ``t`` (``vals``: its struct values, timestamp excluded) and append it."""
        try:
            msg = t._struct.pack(t._size, 68, t.msg_id, ts, *vals)
        except (struct.error, TypeError, OverflowError) as e:
            if not 0 <= ts < 2**64:
                raise ValueError(f"{t.name}: timestamp {ts} us does not fit in a uint64") from None
            raise ValueError(t._explain_pack_error(vals, e)) from None
        t._last_ts = ts
        self._emit(msg)

    def log(
        self,
        level: int | str,
        message: str,
        timestamp_us: int,
        *,
        tag: int | None = None,
    ) -> None:
        """Write a logged string ('L'), or a tagged one ('C') if ``tag`` is given.

        Parameters
        ----------
        level : int or str
            0 (EMERG) .. 7 (DEBUG), a name from :data:`LOG_LEVELS`
            (``"INFO"``, ``"WARNING"``, ...) or a digit ``"0"``..``"7"``.
            Stored as the ASCII digit, as PX4 does.
        message : str
            Text, e.g. ``"[commander] Takeoff detected"``.
        timestamp_us : int
            Timestamp [us].
        tag : int, optional
            Source tag (uint16) for a tagged logged string.
        """
        lvl = self._level(level)
        ts = operator.index(timestamp_us)
        if not 0 <= ts < 2**64:
            raise ValueError(f"log timestamp {ts} us does not fit in a uint64")
        text = str(message).encode("utf-8")
        if tag is None:
            size = 9 + len(text)
            if size > _MAX_MSG_SIZE:
                raise ValueError("logged message too long (> 65526 B)")
            msg = _LOGGING.pack(size, ord("L"), lvl, ts) + text
        else:
            tag = operator.index(tag)
            if not 0 <= tag <= 0xFFFF:
                raise ValueError("tag must be a uint16")
            size = 11 + len(text)
            if size > _MAX_MSG_SIZE:
                raise ValueError("logged message too long (> 65524 B)")
            msg = _LOGGING_TAGGED.pack(size, ord("C"), lvl, tag, ts) + text
        if not self._started:
            self.start()
        self._check_open()
        self._emit(msg)

    def write_dropout(self, duration_ms: int) -> None:
        """Mark lost samples ('O') of ``duration_ms`` milliseconds (0..65535)."""
        d = operator.index(duration_ms)
        if not 0 <= d <= 0xFFFF:
            raise ValueError("dropout duration must be in 0..65535 ms")
        if not self._started:
            self.start()
        self._check_open()
        self._emit(_DROPOUT.pack(2, ord("O"), d))

    @staticmethod
    def _level(level: int | str) -> int:
        if isinstance(level, str):
            s = level.strip().upper()
            if len(s) == 1 and s in "01234567":
                n = int(s)
            elif s in LOG_LEVELS:
                n = LOG_LEVELS[s]
            else:
                raise ValueError(f"unknown log level {level!r}")
        else:
            n = operator.index(level)
            if ord("0") <= n <= ord("7"):  # already an ASCII digit
                n -= ord("0")
            if not 0 <= n <= 7:
                raise ValueError(f"log level must be 0..7, got {level!r}")
        return ord("0") + n
