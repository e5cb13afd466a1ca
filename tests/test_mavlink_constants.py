"""No MAVLink constant is hand-written in nonholo_ctrl/: every MAV_* / MAV_CMD / MAV_RESULT / MAV_MODE_FLAG / type
mask / MAV_FRAME / message id comes from pymavlink's dialect. The audit walks the syntax tree of every module for

- an integer literal (or an expression of them: ``1 << 10``, ``0b111``) bound to a name that reads as a MAVLink
  constant (MAV_*, MAVLINK_*, MSG_*, CMD_*, *TYPE_MASK*, *_IGNORE*, *FRAME*, *MODE_FLAG*, *_MAV_*, *COMP_ID*);
- an integer literal compared with a field that carries a MAVLink enum (``msg.command == 176``), in a module that
  speaks MAVLink;
- an integer literal passed for a field with a MAVLink enum (pymavlink's ``fieldenums_by_name``) of a ``*_send`` or
  ``MAVLink_*_message`` call (``heartbeat_send(6, 8, ...)``, ``command_ack_send(cmd, 0, ...)``); 0 passes for a
  bitmask (no flags);
- a dict of integer keys to names that spell a MAVLink enum (``{0: "ACCEPTED", 1: "TEMPORARILY_REJECTED"}``).

It is checked on snippets that must fail and pass, then on the package."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

import nonholo_ctrl

PACKAGE = Path(nonholo_ctrl.__file__).parent
CONSTANT_NAME = re.compile(r"^_*(MAV|MAVLINK|MSG|CMD)_|TYPE_?MASK|_IGNORE|IGNORE_|FRAME|MODE_FLAG|_MAV_|COMP_ID")
#: Message fields whose values are MAVLink enums, by field name (from every message of the dialect).
ENUM_FIELDS = {name for cls in mavlink.mavlink_map.values() for name in getattr(cls, "fieldenums_by_name", {})}
#: Enums whose values combine bits (0 = no flag is a value, not a hand-written constant).
BITMASKS = {"MAV_MODE_FLAG", "POSITION_TARGET_TYPEMASK", "ATTITUDE_TARGET_TYPEMASK", "MAV_SYS_STATUS_SENSOR",
            "MAV_PROTOCOL_CAPABILITY", "EKF_STATUS_FLAGS", "MAV_DO_REPOSITION_FLAGS"}


def _is_int_literal(node: ast.AST) -> bool:
    if isinstance(node, ast.Constant):
        return isinstance(node.value, int) and not isinstance(node.value, bool)
    if isinstance(node, ast.UnaryOp):
        return _is_int_literal(node.operand)
    if isinstance(node, ast.BinOp):
        return _is_int_literal(node.left) and _is_int_literal(node.right)
    return False


def _target_names(node: ast.Assign | ast.AnnAssign) -> list[str]:
    targets = node.targets if isinstance(node, ast.Assign) else [node.target]
    out = []
    for t in targets:
        if isinstance(t, ast.Name):
            out.append(t.id)
        elif isinstance(t, ast.Attribute):
            out.append(t.attr)
    return out


def _message_class(func: ast.expr):
    name = func.attr if isinstance(func, ast.Attribute) else func.id if isinstance(func, ast.Name) else ""
    if name.endswith("_send"):
        return getattr(mavlink, f"MAVLink_{name[:-5]}_message", None)
    if name.startswith("MAVLink_") and name.endswith("_message"):
        return getattr(mavlink, name, None)
    return None


def _spells_an_enum(node: ast.Dict) -> bool:
    pairs = list(zip(node.keys, node.values, strict=True))
    if len(pairs) < 2 or not all(_is_int_literal(k) and isinstance(v, ast.Constant) and isinstance(v.value, str)
                                 for k, v in pairs):
        return False
    for entries in mavlink.enums.values():
        if all(isinstance(k, ast.Constant) and k.value in entries
               and entries[k.value].name.endswith("_" + v.value) for k, v in pairs):  # type: ignore[union-attr]
            return True
    return False


def hand_written(source: str) -> list[tuple[int, str]]:
    """(line, what) of every hand-written MAVLink constant in ``source``."""
    found = []
    speaks_mavlink = "mavlink" in source.lower()  # field names such as "status" mean MAVLink only there
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Assign | ast.AnnAssign) and node.value is not None and _is_int_literal(node.value):
            found += [(node.lineno, f"{name} = literal") for name in _target_names(node) if CONSTANT_NAME.search(name)]
        elif isinstance(node, ast.Compare) and speaks_mavlink:
            sides = [node.left, *node.comparators]
            fields = [s.attr for s in sides if isinstance(s, ast.Attribute) and s.attr in ENUM_FIELDS]
            if fields and any(_is_int_literal(s) for s in sides):
                found.append((node.lineno, f"{fields[0]} compared with a literal"))
        elif isinstance(node, ast.Call) and (cls := _message_class(node.func)) is not None:
            enums = cls.fieldenums_by_name
            for name, arg in zip(cls.fieldnames, node.args, strict=False):
                if isinstance(arg, ast.Starred):
                    break  # the positions after ``*args`` are unknown
                literal = _is_int_literal(arg)
                zero_flags = isinstance(arg, ast.Constant) and arg.value == 0 and enums.get(name) in BITMASKS
                if name in enums and literal and not zero_flags:
                    found.append((node.lineno, f"{cls.msgname}.{name} = literal"))
        elif isinstance(node, ast.Dict) and _spells_an_enum(node):
            found.append((node.lineno, "a table of a MAVLink enum"))
    return found


@pytest.mark.parametrize("snippet", [
    "MAV_TYPE_GCS = 6",
    "CMD_DO_SET_MODE = 176",
    "_IGNORE_YAW = 1 << 10",
    "TYPE_MASK_VELOCITY_YAW_RATE = 0b0000_0101_1100_0111",
    "MSG_ATTITUDE: int = 30",
    "from pymavlink import mavutil\nif m.command == 400: pass",
    "link.mav.heartbeat_send(18, 8, 0, 0, 4)",
    "link.mav.set_position_target_local_ned_send(0, 1, 1, 8, 1479, 0, 0, 0, 0.5, 0, 0, 0, 0, 0, 0, 0)",
    "link.mav.command_ack_send(m.command, 0, 0, 0, 1, 1)",
    "mav.MAVLink_param_value_message(b'X', 1.0, 9, 1, 0)",
    "RESULTS = {0: 'ACCEPTED', 1: 'TEMPORARILY_REJECTED', 2: 'DENIED'}",
])
def test_the_audit_finds_a_hand_written_constant(snippet):
    assert hand_written(snippet), snippet


@pytest.mark.parametrize("snippet", [
    "MAV_FRAME_BODY_NED = mavlink.MAV_FRAME_BODY_NED",
    "POS_IGNORE = mavlink.POSITION_TARGET_TYPEMASK_X_IGNORE | mavlink.POSITION_TARGET_TYPEMASK_Y_IGNORE",
    "MAX_MESSAGES_PER_TICK = 5000",
    "RESULT_COLUMNS = 3 + 9 + 4",
    "link.mav.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, mavlink.MAV_STATE_ACTIVE)",
    "link.mav.local_position_ned_send(20, 1.0, 2.0, 0, 0, 0, 0)",
    "mav.MAVLink_mission_item_message(*target, seq, frame, command, 0, 1, 0, 0, 0, 0, 1.0, 2.0, 0.0)",
    "if msg.time_boot_ms == 0: pass",
    "label = STATUS[err.status] if 0 <= err.status < len(STATUS) else str(err.status)",
    "_PX4_AUTO_MODES = {1: 'READY', 2: 'TAKEOFF', 3: 'LOITER'}",
])
def test_the_audit_passes_named_constants_and_plain_numbers(snippet):
    assert hand_written(snippet) == [], snippet


def test_no_mavlink_constant_is_hand_written():
    found = [f"{path.relative_to(PACKAGE.parent)}:{line}: {what}" for path in sorted(PACKAGE.rglob("*.py"))
             for line, what in hand_written(path.read_text())]
    assert found == [], "hand-written MAVLink constants (take them from pymavlink's dialect):\n" + "\n".join(found)
