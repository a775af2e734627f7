"""Strict reader of Tacview ACMI 2.x text recordings, written from the format rules.

Rules (see /work/shared/design/tacview-acmi.md): UTF-8 with an optional leading BOM, LF line
endings; line 1 ``FileType=text/acmi/tacview``, line 2 ``FileVersion=2.1`` or ``2.2``; ``//``
comments at the start of a line; a line ending in ``\\`` continues on the next line (joined with a
newline); ``\\,`` is a comma inside a value; body lines are ``#<seconds>`` frames
(non-decreasing), ``<id>,<Prop>=<value>,...`` updates (hex id, no prefix or leading zeros) and
``-<id>`` removals. ``T=`` holds 3, 5, 6 or 9 ``|``-separated fields, an empty field means
unchanged, one notation per object for its whole life; lon/lat are offsets from the global
``ReferenceLongitude``/``ReferenceLatitude``. Any violation raises :class:`AcmiFormatError`.
"""

from __future__ import annotations

import io
import os
import re
import zipfile
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pymap3d

from ppcrl.acmi.writer import EVENT_KINDS

_ID = re.compile(r"^(?:0|[1-9a-fA-F][0-9a-fA-F]*)$")
_NUMBER = re.compile(r"^[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?$")
_PROP = re.compile(r"^[A-Za-z_][A-Za-z0-9_.]*$")
_SPLIT = re.compile(r"(?<!\\),")
_ISO_UTC = re.compile(r"^\d{4}-\d{2}-\d{2}T\d{2}:\d{2}:\d{2}(\.\d+)?Z$")
_HEADER1 = "FileType=text/acmi/tacview"
_VERSIONS = ("2.1", "2.2")
_NOTATIONS = (3, 5, 6, 9)


class AcmiFormatError(ValueError):
    """A broken format rule; ``line`` is the 1-based line number (``None`` for the container)."""

    def __init__(self, line: int | None, rule: str) -> None:
        self.line = line
        self.rule = rule
        super().__init__(rule if line is None else f"line {line}: {rule}")


class Sample(NamedTuple):
    """One transform: time (s), absolute lon/lat (deg), altitude (m), roll/pitch/yaw (deg).

    Roll, pitch and yaw are NaN for the 3- and 5-field notations.
    """

    t: float
    lon: float
    lat: float
    alt: float
    roll: float
    pitch: float
    yaw: float


class Event(NamedTuple):
    """A global ``Event=<type>|<id>|<text>``; ``t`` is its frame time (s)."""

    t: float
    type: str
    id: int
    text: str


@dataclass
class AcmiTrack:
    """One object: latest properties (``T`` excluded), samples, notation, removal time."""

    properties: dict[str, str] = field(default_factory=dict)
    samples: list[Sample] = field(default_factory=list)
    notation: int | None = None
    removed_t: float | None = None

    def array(self) -> np.ndarray:
        """Samples as a (n, 7) float array: t, lon, lat, alt, roll, pitch, yaw."""
        return np.array(self.samples, dtype=float).reshape(-1, 7)


@dataclass
class AcmiFile:
    """A parsed recording. ``objects`` is keyed by the integer value of the hex id."""

    version: str
    global_properties: dict[str, str] = field(default_factory=dict)
    events: list[Event] = field(default_factory=list)
    objects: dict[int, AcmiTrack] = field(default_factory=dict)
    frame_times: list[float] = field(default_factory=list)


def read_acmi(path: str | os.PathLike[str]) -> AcmiFile:
    """Parse a ``.txt.acmi`` text file or a ``.zip.acmi`` zip holding exactly one of them."""
    raw = Path(path).read_bytes()
    if raw.startswith(b"PK"):  # a text recording starts with a BOM or "FileType"
        try:
            with zipfile.ZipFile(io.BytesIO(raw)) as zf:
                members = [n for n in zf.namelist() if n.lower().endswith(".txt.acmi")]
                if len(members) != 1:
                    raise AcmiFormatError(
                        None, f"zip must hold exactly one .txt.acmi member (found {len(members)})"
                    )
                raw = zf.read(members[0])
        except zipfile.BadZipFile as exc:
            raise AcmiFormatError(None, f"not a valid zip container ({exc})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise AcmiFormatError(None, f"file must be UTF-8 ({exc})") from None
    return parse_acmi(text)


def parse_acmi(text: str) -> AcmiFile:
    """Parse the text of an ACMI recording (see the module docstring for the rules)."""
    text = text.removeprefix("\ufeff")
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    for i, line in enumerate(lines, 1):
        if "\r" in line:
            raise AcmiFormatError(i, "LF line endings only (found a CR)")
    if not lines or lines[0] != _HEADER1:
        raise AcmiFormatError(1, f"first line must be exactly '{_HEADER1}'")
    if len(lines) < 2 or lines[1] not in [f"FileVersion={v}" for v in _VERSIONS]:
        raise AcmiFormatError(2, "second line must be 'FileVersion=2.2' (or the older 2.1)")
    parser = _Parser(AcmiFile(version=lines[1].split("=", 1)[1]))
    for number, logical in _logical_lines(lines, start=2):
        parser.line(number, logical)
    return parser.acmi


def to_local(
    acmi: AcmiFile, origin_lat_deg: float, origin_lon_deg: float, origin_alt_m: float
) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """Per object id: ``(times (n,) s, positions (n, 3) m)`` with columns north, east, up.

    Converted with ``pymap3d.geodetic2enu`` about the given geodetic origin (deg, deg, m).
    """
    out: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    for oid, track in acmi.objects.items():
        a = track.array()
        e, n, u = pymap3d.geodetic2enu(
            a[:, 2], a[:, 1], a[:, 3], origin_lat_deg, origin_lon_deg, origin_alt_m
        )
        out[oid] = (a[:, 0].copy(), np.stack([n, e, u], axis=-1).reshape(-1, 3))
    return out


def _logical_lines(lines: list[str], start: int) -> Iterator[tuple[int, str]]:
    """Yield ``(first line number, text)``, joining ``\\``-continued lines, skipping comments."""
    buf: str | None = None
    first = 0
    for i in range(start, len(lines)):
        line = lines[i]
        if buf is None:
            if line.startswith("//"):
                continue
            first, buf = i + 1, line
        else:
            buf += "\n" + line
        if buf.endswith("\\"):
            buf = buf[:-1]
            continue
        yield first, buf
        buf = None
    if buf is not None:
        raise AcmiFormatError(first, "line continuation '\\' at end of file")


def _object_id(number: int, text: str) -> int:
    if not _ID.match(text):
        raise AcmiFormatError(
            number, f"object id must be hexadecimal without prefix or leading zeros: {text!r}"
        )
    return int(text, 16)


def _number(number: int, text: str, what: str) -> float:
    if not _NUMBER.match(text):
        raise AcmiFormatError(number, f"non-numeric value for {what}: {text!r}")
    return float(text)


class _Parser:
    """Line-by-line state machine filling an :class:`AcmiFile`."""

    def __init__(self, acmi: AcmiFile) -> None:
        self.acmi = acmi
        self.t = 0.0
        self.ref_lon = 0.0
        self.ref_lat = 0.0
        self.any_transform = False

    def line(self, number: int, text: str) -> None:
        if text == "":
            return
        if text.startswith("#"):
            t = _number(number, text[1:], "a time frame")
            if self.acmi.frame_times and t < self.acmi.frame_times[-1]:
                raise AcmiFormatError(number, "time frames must be non-decreasing")
            self.t = t
            self.acmi.frame_times.append(t)
        elif text.startswith("-"):
            oid = _object_id(number, text[1:])
            track = self.acmi.objects.get(oid)
            if oid == 0 or track is None or track.removed_t is not None:
                raise AcmiFormatError(number, f"removal of an unknown object {text[1:]!r}")
            track.removed_t = self.t
        else:
            self.update(number, text)

    def update(self, number: int, text: str) -> None:
        parts = _SPLIT.split(text) if "\\" in text else text.split(",")
        oid = _object_id(number, parts[0])
        if len(parts) < 2:
            raise AcmiFormatError(number, "object update needs at least one <Prop>=<value>")
        props: list[tuple[str, str]] = []
        for part in parts[1:]:
            name, eq, value = part.partition("=")
            if not eq or not _PROP.match(name):
                raise AcmiFormatError(
                    number,
                    f"property without '=' or with a bad name (unescaped comma in a text"
                    f" value?): {part!r}",
                )
            props.append((name, value.replace("\\,", ",")))
        if oid == 0:
            for name, value in props:
                self.global_prop(number, name, value)
            return
        track = self.acmi.objects.setdefault(oid, AcmiTrack())
        if track.removed_t is not None:
            raise AcmiFormatError(number, f"object {parts[0]} updated after its removal")
        for name, value in props:
            if name == "T":
                self.transform(number, track, value)
            else:
                track.properties[name] = value

    def global_prop(self, number: int, name: str, value: str) -> None:
        if name == "T":
            raise AcmiFormatError(number, "the global object 0 has no transform T")
        if name in ("ReferenceLongitude", "ReferenceLatitude"):
            if self.any_transform:
                raise AcmiFormatError(number, f"{name} must come before the first transform")
            ref = _number(number, value, name)
            if name == "ReferenceLongitude":
                self.ref_lon = ref
            else:
                self.ref_lat = ref
        elif name == "ReferenceTime" and not _ISO_UTC.match(value):
            raise AcmiFormatError(number, f"ReferenceTime must be ISO-8601 UTC: {value!r}")
        if name == "Event":
            self.event(number, value)
        else:
            self.acmi.global_properties[name] = value

    def event(self, number: int, value: str) -> None:
        parts = value.split("|", 2)
        if len(parts) < 3:
            raise AcmiFormatError(number, "Event needs <Type>|<id>|<text> (text part is mandatory)")
        kind, oid, text = parts
        if kind not in EVENT_KINDS:
            raise AcmiFormatError(number, f"unknown Event type {kind!r} (one of {EVENT_KINDS})")
        self.acmi.events.append(Event(self.t, kind, _object_id(number, oid), text))

    def transform(self, number: int, track: AcmiTrack, value: str) -> None:
        fields = value.split("|")
        n = len(fields)
        if n not in _NOTATIONS:
            raise AcmiFormatError(number, f"T must have 3, 5, 6 or 9 '|'-separated fields, got {n}")
        if track.notation is not None and n != track.notation:
            raise AcmiFormatError(
                number,
                f"transform notation changed from {track.notation} to {n} fields"
                " (one notation per object for its whole life)",
            )
        track.notation = n
        used = 6 if n in (6, 9) else 3  # lon lat alt [roll pitch yaw]; U, V, Heading not kept
        prev = track.samples[-1] if track.samples else None
        offset = (self.ref_lon, self.ref_lat, 0.0, 0.0, 0.0, 0.0)
        vals = [float("nan")] * 6  # absolute lon, lat, alt, roll, pitch, yaw
        for k in range(used):
            if fields[k] != "":
                vals[k] = _number(number, fields[k], f"T field {k + 1}") + offset[k]
            elif prev is None:
                raise AcmiFormatError(number, f"empty T field {k + 1} with no earlier value")
            else:
                vals[k] = prev[k + 1]  # empty field: unchanged
        for k in range(used, n):
            if fields[k] != "":
                _number(number, fields[k], f"T field {k + 1}")
        self.any_transform = True
        track.samples.append(Sample(self.t, *vals))
