"""Write a formation flight as a Tacview ACMI 2.2 text recording.

Follows /work/shared/design/tacview-acmi.md: UTF-8 with a leading BOM, LF line endings, the two
mandatory header lines, global properties on object 0, then ``#<t>`` frames in which every object
has a full 6-field transform ``T=Lon|Lat|Alt|Roll|Pitch|Yaw`` (lon/lat as offsets from the
reference point). Local north/east/up metres are converted to geodetic with pymap3d. The
header, transform and per-frame helpers here are shared with
:class:`ppcrl.acmi.stream.AcmiStream`, which writes the same text one frame at a time.
"""

from __future__ import annotations

import io
import math
import os
import re
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pymap3d

from ppcrl.atomic import write_bytes

G0 = 9.80665
"""Standard gravity, m/s^2."""

COLORS = ("Red", "Orange", "Yellow", "Green", "Cyan", "Blue", "Violet")
"""Object colours Tacview knows."""

EVENT_KINDS = (
    "Message",
    "Bookmark",
    "Debug",
    "LeftArea",
    "Destroyed",
    "TakenOff",
    "Landed",
    "Timeout",
)
"""Event types of the global object."""

#: the header's defaults (the offline writer's and the live stream's)
REFERENCE_TIME = "2026-05-25T00:00:00Z"
TITLE = "ppcrl run"
DATA_SOURCE = "ppcrl"

_ISO_UTC = re.compile(r"^\d{4}-\d{2}-\d{2}T\d{2}:\d{2}:\d{2}(\.\d+)?Z$")


def roll_from_turn(
    v: npt.ArrayLike, psi_dot: npt.ArrayLike, g: float = G0
) -> npt.NDArray[np.float64]:
    """Bank angle (rad) of a coordinated level turn: ``tan(phi) = v * psi_dot / g``.

    ``v`` is airspeed (m/s) and ``psi_dot`` the course rate (rad/s, positive clockwise from north,
    i.e. a right turn), broadcast against each other (any shapes). A right turn gives a positive
    roll (right wing down), as ACMI expects. Returns an array (0-d for scalar inputs).
    """
    if not g > 0:
        raise ValueError(f"g must be positive, got {g}")
    return np.asarray(np.arctan(np.asarray(v, float) * np.asarray(psi_dot, float) / g))


@dataclass(frozen=True, kw_only=True)
class AcmiObject:
    """Static properties of one recorded aircraft.

    ``slot``: position in the formation, the lowest is the leader. ``color`` is one of
    :data:`COLORS`. ``callsign`` is written as ``CallSign`` when given.
    """

    name: str
    type: str = "Air+FixedWing"
    color: str
    group: str
    slot: int
    callsign: str | None = None


@dataclass(frozen=True, kw_only=True)
class AcmiEvent:
    """An event on the global object, written as ``0,Event=<kind>|<id>|<text>``.

    ``t`` (s) is placed in the last frame at or before it. ``kind`` is one of :data:`EVENT_KINDS`.
    ``object_index`` indexes the ``objects`` list (ACMI id ``index + 1``); ``None`` means the
    global object (id ``0``). ``text`` may hold commas and newlines but no backslash.
    """

    t: float
    kind: str
    object_index: int | None
    text: str


def acmi_id(index: int) -> str:
    """ACMI id of object ``index`` (0-based) of the list: hexadecimal of ``index + 1``."""
    return f"{index + 1:x}"


def write_acmi(
    path: str | os.PathLike[str],
    *,
    t: npt.ArrayLike,
    positions: npt.ArrayLike,
    psi: npt.ArrayLike,
    theta: npt.ArrayLike,
    roll: npt.ArrayLike,
    objects: Sequence[AcmiObject],
    origin_lat_deg: float,
    origin_lon_deg: float,
    origin_alt_m: float,
    reference_time: str = REFERENCE_TIME,
    title: str = TITLE,
    data_source: str = DATA_SOURCE,
    events: Sequence[AcmiEvent] = (),
    compress: bool = False,
) -> Path:
    """Write an ACMI 2.2 recording of ``M`` aircraft over ``T`` instants, atomically.

    Args:
        path: output file. With ``compress=True`` a zip (deflate) is written there holding the
            single member ``<stem>.txt.acmi`` (``flight.zip.acmi`` -> ``flight.txt.acmi``).
        t: (T,) seconds since ``reference_time``, non-decreasing; frames are written to 0.01 s.
        positions: (T, M, 3) local metres, x = north, y = east, z = up above ``origin_alt_m``.
            An object absent at an instant (a lost UAV) has NaN in its position and angles
            there: it is removed (``-id``) when it disappears and re-declared if it returns.
        psi: (T, M) course, rad, clockwise from north (written as yaw in [0, 360) deg).
        theta: (T, M) pitch, rad, nose up positive, within [-pi/2, pi/2].
        roll: (T, M) roll, rad, right wing down positive (see :func:`roll_from_turn`).
        objects: M aircraft; object ``k`` gets ACMI id ``hex(k + 1)``.
        origin_lat_deg, origin_lon_deg, origin_alt_m: geodetic origin of the local frame (deg,
            deg, metres above the ellipsoid); it is also the file's reference point.
        reference_time: ISO-8601 UTC time of ``t = 0``.
        title, data_source: global ``Title`` and ``DataSource``.
        events: events, each written in the last frame at or before its time.
        compress: write a ``.zip.acmi`` instead of plain text.

    Returns the path written. Raises ``ValueError`` naming the argument and the broken rule.
    """
    tt, pos, angles = _validate_arrays(t, positions, psi, theta, roll, len(objects))
    _validate_meta(objects, origin_lat_deg, origin_lon_deg, origin_alt_m, reference_time)
    _check_text("title", title)
    _check_text("data_source", data_source)
    frame_events = _place_events(events, tt, len(objects))
    lines = _header_lines(reference_time, origin_lat_deg, origin_lon_deg, title, data_source)
    origin = _LocalOrigin(origin_lat_deg, origin_lon_deg, origin_alt_m)
    transforms = _transforms(pos, angles, origin)
    ids = [acmi_id(k) for k in range(len(objects))]
    first = [_static_props(o) for o in objects]
    present = (~np.isnan(pos[..., 0])).tolist()
    before = [False] * len(objects)
    for k in range(tt.size):
        now = present[k]
        lines += _frame_lines(
            float(tt[k]), transforms[k], now, before, ids, first, frame_events.get(k, ())
        )
        before = now
    data = ("\ufeff" + "\n".join(lines) + "\n").encode("utf-8")
    out = Path(path)
    if compress:
        buf = io.BytesIO()
        with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
            zf.writestr(_member_name(out), data)
        data = buf.getvalue()
    write_bytes(out, data)
    return out


def _member_name(path: Path) -> str:
    name = path.name
    for suffix in (".zip.acmi", ".txt.acmi", ".acmi", ".zip"):
        if name.endswith(suffix) and len(name) > len(suffix):
            name = name[: -len(suffix)]
            break
    return f"{name}.txt.acmi"


def _validate_arrays(
    t: npt.ArrayLike,
    positions: npt.ArrayLike,
    psi: npt.ArrayLike,
    theta: npt.ArrayLike,
    roll: npt.ArrayLike,
    n_objects: int,
) -> tuple[np.ndarray, np.ndarray, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    tt = np.asarray(t, dtype=float)
    if tt.ndim != 1 or tt.size == 0:
        raise ValueError(f"t must be a non-empty 1-D array of seconds, got shape {tt.shape}")
    if not np.all(np.isfinite(tt)):
        raise ValueError("t must be finite (found NaN or inf)")
    pos, angles = _validate_states(positions, psi, theta, roll, (tt.size, n_objects), ("T", "M"))
    bad = np.flatnonzero(np.diff(tt) < 0)
    if bad.size:
        i = int(bad[0])
        raise ValueError(f"t must be non-decreasing (t[{i + 1}]={tt[i + 1]} < t[{i}]={tt[i]})")
    return tt, pos, angles


def _validate_states(
    positions: npt.ArrayLike,
    psi: npt.ArrayLike,
    theta: npt.ArrayLike,
    roll: npt.ArrayLike,
    shape: tuple[int, ...],
    dims: tuple[str, ...],
) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Check positions ``(*shape, 3)`` and angles ``shape``, whose axes are named ``dims``.

    Returns positions and ``(roll, theta, psi)`` as float arrays. NaN is allowed only where a
    whole object is absent (all of its position and angles NaN).
    """
    pos = np.asarray(positions, dtype=float)
    if pos.shape != (*shape, 3):
        label = f"({', '.join(dims)}, 3)"
        raise ValueError(f"positions must have shape {label} = {(*shape, 3)}, got {pos.shape}")
    named = {"positions": pos}
    for name, value in (("psi", psi), ("theta", theta), ("roll", roll)):
        arr = np.asarray(value, dtype=float)
        if arr.shape != shape:
            label = f"({', '.join(dims)}{',' if len(dims) == 1 else ''})"
            raise ValueError(f"{name} must have shape {label} = {shape}, got {arr.shape}")
        named[name] = arr
    if not math.isfinite(sum(float(arr.sum()) for arr in named.values())):  # any NaN or inf
        absent = np.isnan(pos).all(axis=-1)
        for name, arr in named.items():
            if not np.all(np.isfinite(arr) | _absent_like(absent, arr)):
                raise ValueError(
                    f"{name} must be finite (NaN only where a whole object is absent;"
                    " found NaN or inf)"
                )
    if np.any(np.abs(named["theta"]) > np.pi / 2 + 1e-12):  # False for NaN
        raise ValueError("theta must lie within [-pi/2, pi/2] rad")
    return pos, (named["roll"], named["theta"], named["psi"])


def _absent_like(absent: np.ndarray, arr: np.ndarray) -> np.ndarray:
    """Absence (shape of the angles) broadcast to `arr`'s shape, NaN required where absent."""
    mask = absent[..., None] if arr.ndim == absent.ndim + 1 else absent
    return mask & np.isnan(arr)


def _validate_meta(
    objects: Sequence[AcmiObject], lat0: float, lon0: float, h0: float, reference_time: str
) -> None:
    if len(objects) == 0:
        raise ValueError("objects must hold at least one AcmiObject")
    for k, o in enumerate(objects):
        if not isinstance(o, AcmiObject):
            raise ValueError(f"objects[{k}] must be an AcmiObject, got {type(o).__name__}")
        for field in ("name", "type", "group"):
            _check_text(f"objects[{k}].{field}", getattr(o, field), allow_empty=False)
        if o.callsign is not None:
            _check_text(f"objects[{k}].callsign", o.callsign, allow_empty=False)
        if o.color not in COLORS:
            raise ValueError(f"objects[{k}].color must be one of {COLORS}, got {o.color!r}")
        if isinstance(o.slot, bool) or not isinstance(o.slot, int | np.integer):
            raise ValueError(f"objects[{k}].slot must be an int, got {o.slot!r}")
    if not (np.isfinite(lat0) and -90.0 <= lat0 <= 90.0):
        raise ValueError(f"origin_lat_deg must be finite within [-90, 90], got {lat0}")
    if not (np.isfinite(lon0) and -180.0 <= lon0 <= 180.0):
        raise ValueError(f"origin_lon_deg must be finite within [-180, 180], got {lon0}")
    if not np.isfinite(h0):
        raise ValueError(f"origin_alt_m must be finite, got {h0}")
    if not _ISO_UTC.match(reference_time):
        raise ValueError(
            f"reference_time must be ISO-8601 UTC like 2026-05-25T00:00:00Z, got {reference_time!r}"
        )


def _check_text(
    name: str, value: object, *, allow_empty: bool = True, newline: bool = False
) -> None:
    if not isinstance(value, str):
        raise ValueError(f"{name} must be a str, got {type(value).__name__}")
    if not allow_empty and not value:
        raise ValueError(f"{name} must not be empty")
    if "\\" in value or "\r" in value or (not newline and "\n" in value):
        raise ValueError(f"{name} must not contain a backslash, CR or newline: {value!r}")


def _place_events(
    events: Sequence[AcmiEvent], t: np.ndarray, n_objects: int
) -> dict[int, list[str]]:
    """Map frame index -> event lines; an event goes to the last frame at or before its time."""
    out: dict[int, list[str]] = {}
    for k, ev in enumerate(events):
        line = _event_line(k, ev, n_objects)
        if not (np.isfinite(ev.t) and t[0] - 1e-9 <= ev.t <= t[-1] + 1e-9):
            raise ValueError(f"events[{k}].t must lie within [t[0], t[-1]], got {ev.t}")
        frame = max(int(np.searchsorted(t, ev.t + 1e-9, side="right")) - 1, 0)
        out.setdefault(frame, []).append(line)
    return out


def _event_line(k: int, ev: AcmiEvent, n_objects: int) -> str:
    """Check ``events[k]`` (all but its time) and format it as ``0,Event=<kind>|<id>|<text>``."""
    if not isinstance(ev, AcmiEvent):
        raise ValueError(f"events[{k}] must be an AcmiEvent, got {type(ev).__name__}")
    if ev.kind not in EVENT_KINDS:
        raise ValueError(f"events[{k}].kind must be one of {EVENT_KINDS}, got {ev.kind!r}")
    idx = ev.object_index
    if idx is not None and not (isinstance(idx, int | np.integer) and 0 <= idx < n_objects):
        raise ValueError(f"events[{k}].object_index must be None or in [0, {n_objects})")
    _check_text(f"events[{k}].text", ev.text, newline=True)
    obj = "0" if idx is None else acmi_id(int(idx))
    return f"0,Event={ev.kind}|{obj}|{_escape(ev.text)}"


def _header_lines(
    reference_time: str, lat0: float, lon0: float, title: str, data_source: str
) -> list[str]:
    """The two mandatory lines and the global properties, without line ends or BOM."""
    return [
        "FileType=text/acmi/tacview",
        "FileVersion=2.2",
        f"0,ReferenceTime={reference_time}",
        f"0,ReferenceLongitude={float(lon0)!r}",
        f"0,ReferenceLatitude={float(lat0)!r}",
        f"0,Title={_escape(title)}",
        f"0,DataSource={_escape(data_source)}",
    ]


def _frame_lines(
    t: float,
    transforms: Sequence[str],
    present: Sequence[bool],
    before: Sequence[bool],
    ids: Sequence[str],
    first: Sequence[str],
    events: Sequence[str] = (),
) -> list[str]:
    """``#t``, the object lines and the event lines of one instant, without line ends.

    ``before`` is each object's presence at the previous instant (all ``False`` before the
    first). A present object gets its transform, plus its static properties ``first`` when it
    was absent before (first appearance or return); one present before and absent now is
    removed (``-id``).
    """
    lines = [f"#{_fmt_time(t)}"]
    for j, tr in enumerate(transforms):
        if present[j]:
            lines.append(f"{ids[j]},T={tr}" if before[j] else f"{ids[j]},T={tr}{first[j]}")
        elif before[j]:
            lines.append(f"-{ids[j]}")
    lines += events
    return lines


class _LocalOrigin:
    """The geodetic origin of the local frame (deg, deg, m above the ellipsoid)."""

    def __init__(self, lat0: float, lon0: float, h0: float) -> None:
        self.lat0, self.lon0, self.h0 = float(lat0), float(lon0), float(h0)


def _transforms(
    pos: np.ndarray,
    angles: tuple[np.ndarray, np.ndarray, np.ndarray],
    origin: _LocalOrigin,
) -> list[list[str]]:
    """``dLon|dLat|Alt|Roll|Pitch|Yaw`` strings, as nested lists of shape ``pos.shape[:-1]``.

    ``pos`` is ``(T, M, 3)`` or ``(M, 3)`` (then one list of ``M``, in a list).
    """
    lat, lon, alt = pymap3d.enu2geodetic(
        pos[..., 1], pos[..., 0], pos[..., 2], origin.lat0, origin.lon0, origin.h0
    )
    dlon = np.mod(np.asarray(lon) - origin.lon0 + 180.0, 360.0) - 180.0
    dlat = np.asarray(lat) - origin.lat0
    deg = np.round(np.degrees(np.stack(angles, axis=-1)), 1)
    deg[..., 0] = np.mod(deg[..., 0] + 180.0, 360.0) - 180.0
    deg[..., 2] = np.mod(deg[..., 2], 360.0)
    cols = [np.round(dlon, 7), np.round(dlat, 7), np.round(np.asarray(alt), 2)]
    stacked = np.concatenate([np.stack(cols, axis=-1), np.round(deg, 1)], axis=-1) + 0.0
    fmt = "{:.7f}|{:.7f}|{:.2f}|{:.1f}|{:.1f}|{:.1f}".format  # + 0.0 above: -0.0 -> 0.0
    rows = stacked.reshape(-1, *stacked.shape[-2:]).tolist()
    return [[fmt(*row) for row in frame] for frame in rows]


def _static_props(o: AcmiObject) -> str:
    props = f",Name={_escape(o.name)},Type={_escape(o.type)},Color={o.color}"
    props += f",Group={_escape(o.group)},Slot={int(o.slot)}"
    if o.callsign is not None:
        props += f",CallSign={_escape(o.callsign)}"
    return props


def _escape(text: str) -> str:
    """Escape a text value: comma as ``\\,``, newline as a ``\\`` line continuation."""
    return text.replace(",", "\\,").replace("\n", "\\\n")


def _fmt_time(x: float) -> str:
    s = f"{x:.2f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s
