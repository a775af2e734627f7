"""The ACMI text of :func:`ppcrl.acmi.write_acmi`, one frame at a time, for live telemetry.

``BOM + stream.header() + stream.frame(t[0], ...) + stream.frame(t[1], ...) + ...`` is, byte
for byte, the file ``write_acmi`` writes for the same arrays and events: both use the same
header, transform and frame-line code (:mod:`ppcrl.acmi.writer`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from ppcrl.acmi.writer import (
    DATA_SOURCE,
    REFERENCE_TIME,
    TITLE,
    AcmiEvent,
    AcmiObject,
    _check_text,
    _event_line,
    _fmt_time,
    _frame_lines,
    _header_lines,
    _LocalOrigin,
    _static_props,
    _transforms,
    _validate_meta,
    _validate_states,
    acmi_id,
)


class AcmiStream:
    """Formats a formation flight as ACMI 2.2 text, one instant at a time.

    Parameters
    ----------
    objects : Sequence[AcmiObject]
        The ``M`` aircraft; object ``k`` gets ACMI id ``hex(k + 1)``.
    origin_lat_deg, origin_lon_deg, origin_alt_m : float
        Geodetic origin of the local frame (deg, deg, metres above the ellipsoid), also the
        recording's reference point.
    reference_time : str
        ISO-8601 UTC time of ``t = 0``.
    title, data_source : str
        Global ``Title`` and ``DataSource``.

    Raises ``ValueError`` naming the argument, with the same rules as ``write_acmi``.
    The stream remembers which objects the previous frame showed, so that an object's static
    properties go with its first transform (and again when it returns after being absent).
    """

    def __init__(
        self,
        *,
        objects: Sequence[AcmiObject],
        origin_lat_deg: float,
        origin_lon_deg: float,
        origin_alt_m: float,
        reference_time: str = REFERENCE_TIME,
        title: str = TITLE,
        data_source: str = DATA_SOURCE,
    ) -> None:
        objects = tuple(objects)
        _validate_meta(objects, origin_lat_deg, origin_lon_deg, origin_alt_m, reference_time)
        _check_text("title", title)
        _check_text("data_source", data_source)
        lines = _header_lines(reference_time, origin_lat_deg, origin_lon_deg, title, data_source)
        self._header = "".join(line + "\n" for line in lines)
        self._objects = objects
        self._origin = _LocalOrigin(origin_lat_deg, origin_lon_deg, origin_alt_m)
        self._ids = [acmi_id(k) for k in range(len(objects))]
        self._first = [_static_props(o) for o in objects]
        self._present = [False] * len(objects)
        self._t: float | None = None
        self._transforms: list[str] = []

    def header(self) -> str:
        """The header lines (file type, version, global properties), without a BOM.

        Returns
        -------
        str
            The lines ``write_acmi`` writes before its first frame, each ending in ``"\\n"``.
        """
        return self._header

    def frame(
        self,
        t: float,
        positions: npt.ArrayLike,
        psi: npt.ArrayLike,
        theta: npt.ArrayLike,
        roll: npt.ArrayLike,
        events: Sequence[AcmiEvent] = (),
    ) -> str:
        """The ``#t`` line, object lines and event lines of one instant.

        Parameters
        ----------
        t : float
            Seconds since ``reference_time``; not below the previous frame's (written to 0.01 s).
        positions : array_like, shape (M, 3)
            Local metres, x = north, y = east, z = up above ``origin_alt_m``. An absent object
            (a lost UAV) has NaN in its position and angles: it is removed (``-id``) when it
            disappears and re-declared with its static properties if it returns.
        psi : array_like, shape (M,)
            Course, rad, clockwise from north.
        theta : array_like, shape (M,)
            Pitch, rad, nose up positive, within [-pi/2, pi/2].
        roll : array_like, shape (M,)
            Roll, rad, right wing down positive.
        events : Sequence[AcmiEvent]
            Events written in this frame (their ``t`` is not used).

        Returns
        -------
        str
            The lines, each ending in ``"\\n"``, exactly as ``write_acmi`` writes that instant.

        Raises ``ValueError`` naming the argument; the stream's state is then unchanged.
        """
        try:
            tt = float(t)
        except (TypeError, ValueError):
            raise ValueError(f"t must be a number of seconds, got {t!r}") from None
        if not math.isfinite(tt):
            raise ValueError(f"t must be finite, got {t}")
        if self._t is not None and tt < self._t:
            raise ValueError(f"t must be non-decreasing (t={tt} < previous frame's t={self._t})")
        m = len(self._objects)
        pos, angles = _validate_states(positions, psi, theta, roll, (m,), ("M",))
        event_lines = [_event_line(k, ev, m) for k, ev in enumerate(events)]
        now = (~np.isnan(pos[:, 0])).tolist()
        tr = _transforms(pos, angles, self._origin)[0]
        lines = _frame_lines(tt, tr, now, self._present, self._ids, self._first, event_lines)
        self._present, self._t, self._transforms = now, tt, tr
        return "\n".join(lines) + "\n"

    def snapshot(self) -> str:
        """The last frame with every present object declared in full (its static
        properties with its transform): what a client that joins late needs to see every
        object at once ("" before the first frame).

        Returns
        -------
        str
            The ``#t`` line and one line per present object, each ending in ``"\\n"``.
        """
        if self._t is None:
            return ""
        lines = [f"#{_fmt_time(self._t)}"]
        for j, tr in enumerate(self._transforms):
            if self._present[j]:
                lines.append(f"{self._ids[j]},T={tr}{self._first[j]}")
        return "\n".join(lines) + "\n"
