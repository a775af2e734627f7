"""ACMI writer/reader: round trip of a synthetic formation, file rules, strict rejections."""

from __future__ import annotations

import math
import re
import zipfile
from pathlib import Path

import numpy as np
import pytest

from ppcrl.acmi import (
    AcmiEvent,
    AcmiFormatError,
    AcmiObject,
    parse_acmi,
    read_acmi,
    roll_from_turn,
    to_local,
    write_acmi,
)

LAT0, LON0, ALT0 = 34.0, 108.9, 400.0
OFFSETS = np.array([[0.0, 0.0], [-30.0, -30.0], [-30.0, 30.0], [-60.0, -60.0], [-60.0, 60.0]])
"""Leader then four followers in a V: (forward, right) metres in the leader's frame."""


def _flight() -> dict:
    """Leader plus four followers in a right turn (0.1 rad/s) while climbing at 2 m/s."""
    t = np.round(np.arange(0.0, 30.01, 0.1), 2)
    v, w, climb = 20.0, 0.1, 2.0
    psi_l = -0.5 + w * t  # crosses north: yaw must wrap into [0, 360)
    north = (v / w) * np.sin(psi_l)
    east = -(v / w) * np.cos(psi_l)
    c, s = np.cos(psi_l)[:, None], np.sin(psi_l)[:, None]
    fwd, right = OFFSETS[:, 0][None], OFFSETS[:, 1][None]
    pos = np.stack(
        [
            north[:, None] + c * fwd - s * right,
            east[:, None] + s * fwd + c * right,
            np.broadcast_to((50.0 + climb * t)[:, None], (t.size, 5)),
        ],
        axis=-1,
    )
    psi = np.broadcast_to(psi_l[:, None], (t.size, 5)).copy()
    speed = v * (1.0 + w * OFFSETS[:, 1] / v)[None]  # outer wingmen fly faster
    roll = roll_from_turn(speed, w) * np.ones((t.size, 1))
    theta = np.full_like(psi, math.atan2(climb, v))
    objects = [AcmiObject(name="Leader", color="Red", group="V", slot=0, callsign="Lead")]
    objects += [AcmiObject(name=f"F{k}", color="Blue", group="V", slot=k) for k in range(1, 5)]
    events = [
        AcmiEvent(t=0.0, kind="Bookmark", object_index=None, text="start, climb"),
        AcmiEvent(t=12.3, kind="Message", object_index=2, text="F2, in position, ok"),
        AcmiEvent(t=30.0, kind="Bookmark", object_index=0, text="end\nline two"),
    ]
    return dict(t=t, positions=pos, psi=psi, theta=theta, roll=roll, objects=objects, events=events)


def _write(path: Path, flight: dict, **kw) -> Path:
    return write_acmi(
        path, origin_lat_deg=LAT0, origin_lon_deg=LON0, origin_alt_m=ALT0, **flight, **kw
    )


@pytest.fixture(scope="module")
def flight() -> dict:
    return _flight()


@pytest.fixture(scope="module")
def written(tmp_path_factory, flight) -> Path:
    return _write(tmp_path_factory.mktemp("acmi") / "flight.txt.acmi", flight)


def test_round_trip_positions_within_5cm(written, flight):
    acmi = read_acmi(written)
    local = to_local(acmi, LAT0, LON0, ALT0)
    assert sorted(local) == [1, 2, 3, 4, 5]
    for k in range(5):
        times, neu = local[k + 1]
        np.testing.assert_allclose(times, flight["t"], atol=1e-9)
        err = np.abs(neu - flight["positions"][:, k]).max()
        assert err < 0.05, f"object {k}: max error {err:.4f} m"


def test_angles_round_trip(written, flight):
    acmi = read_acmi(written)
    for k in range(5):
        a = acmi.objects[k + 1].array()
        np.testing.assert_allclose(a[:, 4], np.degrees(flight["roll"][:, k]), atol=0.051)
        np.testing.assert_allclose(a[:, 5], np.degrees(flight["theta"][:, k]), atol=0.051)
        yaw = np.degrees(flight["psi"][:, k]) % 360.0
        dyaw = (a[:, 6] - yaw + 180.0) % 360.0 - 180.0
        assert np.abs(dyaw).max() <= 0.051
        assert np.all((a[:, 6] >= 0.0) & (a[:, 6] < 360.0))
    assert np.all(acmi.objects[3].array()[:, 4] > 0)  # right turn: right wing down


def test_header_globals_and_objects(written):
    raw = written.read_bytes()
    assert raw.startswith(b"\xef\xbb\xbfFileType=text/acmi/tacview\nFileVersion=2.2\n")
    assert b"\r" not in raw
    acmi = read_acmi(written)
    assert acmi.version == "2.2"
    g = acmi.global_properties
    assert g["ReferenceTime"] == "2026-05-25T00:00:00Z"
    assert float(g["ReferenceLongitude"]) == LON0 and float(g["ReferenceLatitude"]) == LAT0
    assert g["Title"] == "ppcrl run" and g["DataSource"] == "ppcrl"
    objs = acmi.objects
    assert len(objs) == 5
    assert [objs[i].properties["Name"] for i in range(1, 6)] == ["Leader", "F1", "F2", "F3", "F4"]
    slots = {i: int(o.properties["Slot"]) for i, o in objs.items()}
    assert min(slots, key=slots.__getitem__) == 1  # leader has the lowest slot
    assert all(o.properties["Type"] == "Air+FixedWing" for o in objs.values())
    assert all(objs[i].properties["Color"] != objs[1].properties["Color"] for i in range(2, 6))
    assert objs[1].properties["CallSign"] == "Lead"


def test_every_frame_has_full_six_field_transform(written, flight):
    text = written.read_text(encoding="utf-8-sig")
    frames = text.split("\n#")[1:]
    assert len(frames) == flight["t"].size
    for frame in frames:
        lines = frame.split("\n")
        tlines = [ln for ln in lines if re.match(r"^[1-9a-f][0-9a-f]*,T=", ln)]
        assert [ln.split(",", 1)[0] for ln in tlines] == ["1", "2", "3", "4", "5"]
        for ln in tlines:
            fields = ln.split(",")[1].removeprefix("T=").split("|")
            assert len(fields) == 6 and all(fields), ln
    acmi = read_acmi(written)
    assert all(o.notation == 6 for o in acmi.objects.values())
    assert all(len(o.samples) == flight["t"].size for o in acmi.objects.values())
    assert acmi.frame_times == pytest.approx(list(flight["t"]))


def test_events_at_their_times_with_escapes(written):
    text = written.read_text(encoding="utf-8")
    assert "0,Event=Message|3|F2\\, in position\\, ok\n" in text
    events = read_acmi(written).events
    assert [(e.t, e.type, e.id, e.text) for e in events] == [
        (0.0, "Bookmark", 0, "start, climb"),
        (12.3, "Message", 3, "F2, in position, ok"),
        (30.0, "Bookmark", 1, "end\nline two"),
    ]


def test_compressed_zip_reads_back_the_same(tmp_path, written, flight):
    out = _write(tmp_path / "flight.zip.acmi", flight, compress=True)
    with zipfile.ZipFile(out) as zf:
        assert zf.namelist() == ["flight.txt.acmi"]
        assert zf.infolist()[0].compress_type == zipfile.ZIP_DEFLATED
    assert out.stat().st_size < written.stat().st_size / 3
    assert read_acmi(out) == read_acmi(written)
    assert [p.name for p in tmp_path.iterdir()] == ["flight.zip.acmi"]  # no temp file left


def test_roll_from_turn_sign_and_value():
    assert float(roll_from_turn(20.0, 0.1)) == pytest.approx(math.atan(2.0 / 9.80665))
    assert float(roll_from_turn(20.0, -0.1)) == pytest.approx(-math.atan(2.0 / 9.80665))
    r = roll_from_turn(np.array([[10.0], [30.0]]), np.array([0.0, 0.2]))
    assert r.shape == (2, 2) and r[0, 0] == 0.0
    assert r[1, 1] == pytest.approx(math.atan(6.0 / 9.80665))


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (dict(positions=np.zeros((301, 5, 2))), "positions must have shape"),
        (dict(psi=np.zeros((301, 4))), "psi must have shape"),
        (dict(t=np.zeros((301, 1))), "t must be a non-empty 1-D"),
        (dict(roll="nan"), "roll must be finite"),
        (dict(positions="nan"), "positions must be finite"),
        (dict(t="decreasing"), "t must be non-decreasing"),
        (dict(objects="short"), "positions must have shape"),
        (dict(theta=np.full((301, 5), 2.0)), "theta must lie within"),
        (dict(events=[AcmiEvent(t=99.0, kind="Message", object_index=0, text="x")]), "events"),
        (dict(events=[AcmiEvent(t=1.0, kind="Chat", object_index=0, text="x")]), "kind"),
        (dict(events=[AcmiEvent(t=1.0, kind="Message", object_index=0, text="a\\b")]), "backslash"),
    ],
)
def test_writer_rejects_bad_inputs(tmp_path, flight, change, message):
    f = dict(flight)
    for key, value in change.items():
        if isinstance(value, str) and value == "nan":
            arr = np.array(f[key], dtype=float)
            arr[(3, 1, 0)[: arr.ndim]] = np.nan  # one value: not a whole absent object
            value = arr
        elif isinstance(value, str) and value == "decreasing":
            value = f["t"].copy()
            value[10] = 0.5
        elif isinstance(value, str) and value == "short":
            value = f["objects"][:4]
        f[key] = value
    with pytest.raises(ValueError, match=message):
        _write(tmp_path / "bad.acmi", f)
    assert not list(tmp_path.iterdir())


GOOD = """\ufeffFileType=text/acmi/tacview
FileVersion=2.2
// a comment
0,ReferenceTime=2026-05-25T00:00:00Z
0,ReferenceLongitude=108.9
0,ReferenceLatitude=34
1,T=0|0|400|0|0|90,Name=Lead\\, one,Color=Red
#0.5
1,T=0.001||401|||
0,Event=Message|1|multi\\
line
a,T=0|0|10
#1
-1
a,T=0.5|0.5|
"""


def test_reader_accepts_rules():
    acmi = parse_acmi(GOOD)
    lead, other = acmi.objects[1], acmi.objects[10]
    assert lead.properties["Name"] == "Lead, one"
    assert [s.t for s in lead.samples] == [0.0, 0.5]  # line before the first frame: t = 0
    assert lead.samples[1] == pytest.approx((0.5, 108.901, 34.0, 401.0, 0.0, 0.0, 90.0))
    assert lead.removed_t == 1.0
    assert acmi.events == [(0.5, "Message", 1, "multi\nline")]
    assert other.notation == 3 and other.samples[-1][1:4] == pytest.approx((109.4, 34.5, 10.0))
    assert math.isnan(other.samples[0].roll)


def _replace(old: str, new: str) -> str:
    assert old in GOOD
    return GOOD.replace(old, new, 1)


@pytest.mark.parametrize(
    ("text", "rule"),
    [
        (_replace("FileType=text/acmi/tacview\n", ""), "line 1: first line must be exactly"),
        (
            _replace("FileType=text/acmi/tacview", "FileType=text/acmi"),
            "first line must be exactly",
        ),
        (
            _replace("FileVersion=2.2", "FileVersion=3.0"),
            "line 2: second line must be 'FileVersion",
        ),
        (_replace("\nFileVersion=2.2", ""), "line 2: second line must be"),
        (_replace("1,T=0|0|400|0|0|90", "01,T=0|0|400|0|0|90"), "line 7: object id must be hex"),
        (_replace("a,T=0|0|10", "1g,T=0|0|10"), "object id must be hexadecimal"),
        (_replace("-1", "-0x1"), "object id must be hexadecimal"),
        (_replace("|401|||", "|401|"), "line 9: T must have 3, 5, 6 or 9"),
        (_replace("0|0|400|0|0|90", "0|abc|400|0|0|90"), "non-numeric value for T field 2"),
        (_replace("0|0|400|0|0|90", "0|nan|400|0|0|90"), "non-numeric value"),
        (_replace("#1", "#x1"), "non-numeric value for a time frame"),
        (_replace("#1", "#0.4"), "line 13: time frames must be non-decreasing"),
        (_replace("Name=Lead\\, one", "Name=Lead, one"), "unescaped comma"),
        (_replace("Color=Red", "Color=Red,"), "unescaped comma"),
        (GOOD + "0,Event=Message|1|dangling\\\n", "line 16: line continuation"),
        (_replace("Message|1|multi\\\nline", "Message|1"), "text part is mandatory"),
        (_replace("Message|1|multi", "Chat|1|multi"), "unknown Event type"),
        (_replace("a,T=0.5|0.5|", "a,T=0.5|0.5|1|0|0|0"), "notation changed from 3 to 6"),
        (_replace("1,T=0|0|400|0|0|90", "1,T=0||400|0|0|90"), "empty T field 2 with no earlier"),
        (_replace("-1", "-7"), "removal of an unknown object"),
        (GOOD + "1,T=0|0|1|0|0|0\n", "updated after its removal"),
        (_replace("\nFileVersion=2.2\n", "\nFileVersion=2.2\r\n"), "LF line endings only"),
        (_replace("ReferenceTime=2026-05-25T00:00:00Z", "ReferenceTime=today"), "ISO-8601"),
        (GOOD + "0,ReferenceLongitude=1\n", "must come before the first transform"),
        (_replace("Color=Red", "Color=Red,=x"), "bad name"),
    ],
)
def test_reader_rejects_malformed(text, rule):
    with pytest.raises(AcmiFormatError, match=re.escape(rule)):
        parse_acmi(text)


@pytest.mark.parametrize("members", [["a.txt", "b.csv"], ["a.txt.acmi", "b.txt.acmi"]])
def test_reader_rejects_zip_without_single_member(tmp_path, members):
    path = tmp_path / "bad.zip.acmi"
    with zipfile.ZipFile(path, "w") as zf:
        for name in members:
            zf.writestr(name, GOOD)
    found = sum(m.endswith(".txt.acmi") for m in members)
    with pytest.raises(AcmiFormatError, match=f"exactly one .txt.acmi member \\(found {found}\\)"):
        read_acmi(path)


def test_reader_error_is_value_error_with_line():
    with pytest.raises(ValueError) as info:
        parse_acmi(_replace("#1", "#0.4"))
    assert isinstance(info.value, AcmiFormatError) and info.value.line == 13


def test_an_absent_object_is_removed_when_it_disappears(tmp_path, flight):
    f = dict(flight)
    pos = np.array(f["positions"], dtype=float)
    angles = {k: np.array(f[k], dtype=float) for k in ("psi", "theta", "roll")}
    pos[100:, 2] = np.nan  # object 3 (ACMI id 3) lost at the 101st instant
    for a in angles.values():
        a[100:, 2] = np.nan
    acmi = read_acmi(_write(tmp_path / "lost.acmi", {**f, "positions": pos, **angles}))
    track = acmi.objects[3]
    assert track.removed_t == pytest.approx(f["t"][100])
    assert len(track.samples) == 100 and len(acmi.objects[2].samples) == len(f["t"])
    local = to_local(acmi, LAT0, LON0, ALT0)
    assert np.abs(local[3][1] - pos[:100, 2]).max() < 0.05
