"""Layouts handed out by name, and the controller kinds declared once."""

import typing

import pytest

from ppcrl.core import kinds, layout, record
from ppcrl.core.layout import Rows
from ppcrl.scenario.schema import Controller


def test_rows_are_consecutive_and_named() -> None:
    rows = Rows()
    assert rows("a") == 0 and rows("v", 3) == 1 and rows("w", 2, ("p", "q")) == 4
    assert rows.names == ["a", "v_x", "v_y", "v_z", "p", "q"] and rows.size == 6
    with pytest.raises(ValueError, match="2 rows, 1 names"):
        rows("bad", 2, ("only",))


def test_the_log_names_match_their_rows() -> None:
    names = layout.LOG_NAMES_FIXED
    assert len(names) == layout.NLOG_FIXED == len(set(names))
    assert names[layout.LOG_STATE] == "x" and names[layout.LOG_CMD + 2] == "theta_cmd"
    assert names[layout.LOG_OMEGA + 1] == "omega_y" and names[layout.LOG_ACTOR_OUT] == (
        "actor_out_norm"
    )


def test_the_record_holds_every_copied_parameter_once() -> None:
    rows = [r for r, _ in record.COPIED]
    assert len(rows) == len(set(rows)) and max(rows) < record.NODES
    assert record.rows(7) == record.NODES + 7 * record.NB
    assert record.D0 + 3 == record.DM and record.DM + 3 == record.D1


def test_the_kinds_are_declared_once() -> None:
    assert typing.get_args(kinds.ControllerKind) == tuple(kinds.KINDS)
    assert [kinds.KINDS[n] for n in ("ppc-rl", "no-rl", "no-ppc", "literal")] == [
        kinds.PPC_RL,
        kinds.NO_RL,
        kinds.NO_PPC,
        kinds.LITERAL,
    ]
    assert len(kinds.PPC_ON) == len(kinds.ACTOR_GAIN) == len(kinds.KINDS)
    assert typing.get_args(Controller.model_fields["kind"].annotation) == tuple(kinds.KINDS)
