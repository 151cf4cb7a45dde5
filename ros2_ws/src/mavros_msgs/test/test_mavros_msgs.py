"""mavros_msgs (our wire-compatible copy of all of MAVROS's): field names, types, order, constants, defaults,
and CDR round trips.

The expected lists are MAVROS's (ros2 branch) definitions: written out for the interfaces the graph uses,
and for every interface in mavros_upstream.json. A real MAVROS node must be able to talk to ours and code
built against MAVROS's package must build against ours, so a mismatch is a bug in msg/ or srv/, not here.
"""

import re

import pytest

rclpy_serialization = pytest.importorskip('rclpy.serialization')
serialize_message = rclpy_serialization.serialize_message
deserialize_message = rclpy_serialization.deserialize_message


def roundtrip(msg):
    return deserialize_message(serialize_message(msg), type(msg))


def fields(cls):
    return dict(cls.get_fields_and_field_types())


def test_state_fields_and_modes():
    from mavros_msgs.msg import State

    assert fields(State) == {
        'header': 'std_msgs/Header',
        'connected': 'boolean',
        'armed': 'boolean',
        'guided': 'boolean',
        'manual_input': 'boolean',
        'mode': 'string',
        'system_status': 'uint8',
    }
    assert list(fields(State)) == ['header', 'connected', 'armed', 'guided', 'manual_input', 'mode', 'system_status']
    px4 = {
        'MANUAL': 'MANUAL',
        'ACRO': 'ACRO',
        'ALTITUDE': 'ALTCTL',
        'POSITION': 'POSCTL',
        'OFFBOARD': 'OFFBOARD',
        'STABILIZED': 'STABILIZED',
        'RATTITUDE': 'RATTITUDE',
        'MISSION': 'AUTO.MISSION',
        'LOITER': 'AUTO.LOITER',
        'RTL': 'AUTO.RTL',
        'LAND': 'AUTO.LAND',
        'RTGS': 'AUTO.RTGS',
        'READY': 'AUTO.READY',
        'TAKEOFF': 'AUTO.TAKEOFF',
    }
    for name, value in px4.items():
        assert getattr(State, 'MODE_PX4_' + name) == value
    assert State.MODE_APM_COPTER_GUIDED == 'GUIDED'
    msg = State(connected=True, armed=True, guided=True, manual_input=False, mode='OFFBOARD', system_status=4)
    msg.header.frame_id = 'x'
    back = roundtrip(msg)
    assert back.connected and back.armed and back.guided and not back.manual_input
    assert back.mode == 'OFFBOARD' and back.system_status == 4 and back.header.frame_id == 'x'


def test_extended_state():
    from mavros_msgs.msg import ExtendedState

    assert fields(ExtendedState) == {'header': 'std_msgs/Header', 'vtol_state': 'uint8', 'landed_state': 'uint8'}
    assert (
        ExtendedState.VTOL_STATE_UNDEFINED,
        ExtendedState.VTOL_STATE_TRANSITION_TO_FW,
        ExtendedState.VTOL_STATE_TRANSITION_TO_MC,
        ExtendedState.VTOL_STATE_MC,
        ExtendedState.VTOL_STATE_FW,
    ) == (0, 1, 2, 3, 4)
    assert (
        ExtendedState.LANDED_STATE_UNDEFINED,
        ExtendedState.LANDED_STATE_ON_GROUND,
        ExtendedState.LANDED_STATE_IN_AIR,
        ExtendedState.LANDED_STATE_TAKEOFF,
        ExtendedState.LANDED_STATE_LANDING,
    ) == (0, 1, 2, 3, 4)
    assert roundtrip(ExtendedState(landed_state=2)).landed_state == 2


def test_position_target_fields_and_constants():
    from mavros_msgs.msg import PositionTarget as PT

    assert list(fields(PT).items()) == [
        ('header', 'std_msgs/Header'),
        ('coordinate_frame', 'uint8'),
        ('type_mask', 'uint16'),
        ('position', 'geometry_msgs/Point'),
        ('velocity', 'geometry_msgs/Vector3'),
        ('acceleration_or_force', 'geometry_msgs/Vector3'),
        ('yaw', 'float'),
        ('yaw_rate', 'float'),
    ]
    assert (PT.FRAME_LOCAL_NED, PT.FRAME_LOCAL_OFFSET_NED, PT.FRAME_BODY_NED, PT.FRAME_BODY_OFFSET_NED) == (1, 7, 8, 9)
    masks = {
        'IGNORE_PX': 1,
        'IGNORE_PY': 2,
        'IGNORE_PZ': 4,
        'IGNORE_VX': 8,
        'IGNORE_VY': 16,
        'IGNORE_VZ': 32,
        'IGNORE_AFX': 64,
        'IGNORE_AFY': 128,
        'IGNORE_AFZ': 256,
        'FORCE': 512,
        'IGNORE_YAW': 1024,
        'IGNORE_YAW_RATE': 2048,
    }
    for name, value in masks.items():
        assert getattr(PT, name) == value, name
    msg = PT(
        coordinate_frame=PT.FRAME_BODY_NED,
        type_mask=PT.IGNORE_PX
        | PT.IGNORE_PY
        | PT.IGNORE_PZ
        | PT.IGNORE_AFX
        | PT.IGNORE_AFY
        | PT.IGNORE_AFZ
        | PT.IGNORE_YAW,
        yaw_rate=0.5,
    )
    msg.velocity.x = 1.5
    back = roundtrip(msg)
    assert back.coordinate_frame == 8 and back.type_mask == 0b10111000111
    assert back.velocity.x == 1.5 and back.yaw_rate == pytest.approx(0.5)


def test_attitude_target():
    from mavros_msgs.msg import AttitudeTarget as AT

    assert list(fields(AT).items()) == [
        ('header', 'std_msgs/Header'),
        ('type_mask', 'uint8'),
        ('orientation', 'geometry_msgs/Quaternion'),
        ('body_rate', 'geometry_msgs/Vector3'),
        ('thrust', 'float'),
    ]
    assert (AT.IGNORE_ROLL_RATE, AT.IGNORE_PITCH_RATE, AT.IGNORE_YAW_RATE, AT.IGNORE_THRUST, AT.IGNORE_ATTITUDE) == (
        1,
        2,
        4,
        64,
        128,
    )
    assert roundtrip(AT(thrust=0.6)).thrust == pytest.approx(0.6)


def test_command_bool_and_set_mode():
    from mavros_msgs.srv import CommandBool, SetMode

    assert fields(CommandBool.Request) == {'value': 'boolean'}
    assert list(fields(CommandBool.Response).items()) == [('success', 'boolean'), ('result', 'uint8')]
    assert list(fields(SetMode.Request).items()) == [('base_mode', 'uint8'), ('custom_mode', 'string')]
    assert fields(SetMode.Response) == {'mode_sent': 'boolean'}
    modes = {
        'PREFLIGHT': 0,
        'STABILIZE_DISARMED': 80,
        'STABILIZE_ARMED': 208,
        'MANUAL_DISARMED': 64,
        'MANUAL_ARMED': 192,
        'GUIDED_DISARMED': 88,
        'GUIDED_ARMED': 216,
        'AUTO_DISARMED': 92,
        'AUTO_ARMED': 220,
        'TEST_DISARMED': 66,
        'TEST_ARMED': 194,
    }
    for name, value in modes.items():
        assert getattr(SetMode.Request, 'MAV_MODE_' + name) == value
    assert roundtrip(CommandBool.Request(value=True)).value
    back = roundtrip(CommandBool.Response(success=True, result=0))
    assert back.success and back.result == 0
    assert roundtrip(SetMode.Request(base_mode=0, custom_mode='OFFBOARD')).custom_mode == 'OFFBOARD'
    assert roundtrip(SetMode.Response(mode_sent=True)).mode_sent


def test_command_long_tol_param_get():
    from mavros_msgs.msg import ParamValue
    from mavros_msgs.srv import CommandLong, CommandTOL, ParamGet

    assert list(fields(CommandLong.Request)) == [
        'broadcast',
        'command',
        'confirmation',
        'param1',
        'param2',
        'param3',
        'param4',
        'param5',
        'param6',
        'param7',
    ]
    assert fields(CommandLong.Request)['command'] == 'uint16'
    assert fields(CommandLong.Request)['confirmation'] == 'uint8'
    assert list(fields(CommandLong.Response).items()) == [('success', 'boolean'), ('result', 'uint8')]
    assert list(fields(CommandTOL.Request)) == ['min_pitch', 'yaw', 'latitude', 'longitude', 'altitude']
    assert set(fields(CommandTOL.Request).values()) == {'float'}
    assert fields(ParamValue) == {'integer': 'int64', 'real': 'double'}
    assert fields(ParamGet.Request) == {'param_id': 'string'}
    assert fields(ParamGet.Response) == {'success': 'boolean', 'value': 'mavros_msgs/ParamValue'}
    back = roundtrip(CommandLong.Request(command=400, param1=1.0, param2=21196.0))
    assert back.command == 400 and back.param2 == 21196.0
    back = roundtrip(ParamGet.Response(success=True, value=ParamValue(integer=3, real=0.0)))
    assert back.success and back.value.integer == 3


# ------------------------------------------------------------------- every interface against MAVROS's own

import json  # noqa: E402
from pathlib import Path  # noqa: E402

PKG = Path(__file__).resolve().parents[1]
UPSTREAM = json.loads((PKG / 'test' / 'mavros_upstream.json').read_text())
"""MAVROS's definitions (mavlink/mavros, branch ros2, mavros_msgs/msg and srv; release 2.12.0), as parsed by
rosidl_adapter: interface -> {fields: [name, type, default], constants: [name, type, value]} (services: a
[request, response] pair). Generated once from the upstream files; a change here is a change upstream."""

_PRIMITIVE = {'float32': 'float', 'float64': 'double', 'bool': 'boolean', 'byte': 'octet', 'char': 'uint8'}


def python_type(rosidl_type: str) -> str:
    """A .msg type (``float32[<=3]``) as the generated class reports it (``sequence<float, 3>``)."""
    base, bracket, rest = rosidl_type.partition('[')
    m = re.match(r'^(w?string)<=(\d+)$', base)
    base = f'{m.group(1)}<{m.group(2)}>' if m else _PRIMITIVE.get(base, base)
    if not bracket:
        return base
    size = rest[:-1]
    if size == '':
        return f'sequence<{base}>'
    if size.startswith('<='):
        return f'sequence<{base}, {size[2:]}>'
    return f'{base}[{size}]'


def _parse_source(kind, name):
    from rosidl_adapter import parser

    path = PKG / kind / f'{name}.{kind}'
    if kind == 'msg':
        specs = [parser.parse_message_file('mavros_msgs', str(path))]
    else:
        srv = parser.parse_service_file('mavros_msgs', str(path))
        specs = [srv.request, srv.response]
    out = [
        {
            'fields': [[f.name, str(f.type), f.default_value] for f in s.fields],
            'constants': [[c.name, c.type, c.value] for c in s.constants],
        }
        for s in specs
    ]
    return out[0] if kind == 'msg' else out


def test_every_mavros_interface_is_defined():
    ours = {f'{p.parent.name}/{p.stem}' for p in PKG.glob('msg/*.msg')} | {
        f'srv/{p.stem}' for p in PKG.glob('srv/*.srv')
    }
    assert len(UPSTREAM) == 125
    assert ours == set(UPSTREAM)


@pytest.mark.parametrize('key', sorted(UPSTREAM))
def test_definition_equals_upstream(key):
    """The .msg / .srv source: every field (name, type, order, default) and constant (name, type, value)."""
    pytest.importorskip('rosidl_adapter')
    kind, name = key.split('/')
    assert _parse_source(kind, name) == UPSTREAM[key]


def _check_class(cls, want, where):
    assert list(cls.get_fields_and_field_types().items()) == [(n, python_type(t)) for n, t, _ in want['fields']], where
    for cname, _ctype, value in want['constants']:
        assert getattr(cls, cname) == value, f'{where}.{cname}'
    msg = cls()
    for fname, _t, default in want['fields']:
        if default is not None:
            assert getattr(msg, fname) == default, f'{where}.{fname}'
    back = roundtrip(msg)
    assert type(back) is cls


@pytest.mark.parametrize('key', sorted(UPSTREAM))
def test_generated_interface_equals_upstream(key):
    """The built package (what rclpy code imports): fields in order with their types, constants, defaults,
    and a CDR round trip through its type support."""
    import importlib

    kind, name = key.split('/')
    cls = getattr(importlib.import_module(f'mavros_msgs.{kind}'), name)
    if kind == 'msg':
        _check_class(cls, UPSTREAM[key], key)
    else:
        _check_class(cls.Request, UPSTREAM[key][0], key + '.Request')
        _check_class(cls.Response, UPSTREAM[key][1], key + '.Response')
