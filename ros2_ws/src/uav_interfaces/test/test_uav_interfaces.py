"""uav_interfaces: the generated messages import, construct with data, and survive a CDR round trip."""

import math

import pytest

rclpy_serialization = pytest.importorskip('rclpy.serialization')
serialize_message = rclpy_serialization.serialize_message
deserialize_message = rclpy_serialization.deserialize_message


def roundtrip(msg):
    data = serialize_message(msg)
    assert isinstance(data, bytes) and len(data) > 0
    return deserialize_message(data, type(msg))


def test_scan_delta_roundtrip():
    from uav_interfaces.msg import ScanDelta

    msg = ScanDelta()
    msg.header.frame_id = 'base_link'
    msg.header.stamp.sec = 12
    msg.header.stamp.nanosec = 500
    msg.angle_min = -math.pi
    msg.angle_increment = math.radians(1.0)
    msg.range_min = 0.06
    msg.range_max = 5.0
    msg.ranges = [1.0 + 0.01 * i for i in range(360)]
    msg.delta = [0.0] * 359 + [-0.5]
    msg.ego_motion.x = 0.1
    msg.ego_motion.y = -0.02
    msg.ego_motion.theta = 0.01
    msg.dt = 0.05
    back = roundtrip(msg)
    assert back.header.frame_id == 'base_link' and back.header.stamp.sec == 12
    assert len(back.ranges) == 360 and len(back.delta) == 360
    assert back.ranges[359] == pytest.approx(4.59, abs=1e-5)
    assert back.delta[-1] == pytest.approx(-0.5)
    assert back.ego_motion.x == pytest.approx(0.1) and back.ego_motion.theta == pytest.approx(0.01)
    assert back.dt == pytest.approx(0.05) and back.range_max == pytest.approx(5.0)


def test_scan_delta_keeps_inf():
    from uav_interfaces.msg import ScanDelta

    back = roundtrip(ScanDelta(ranges=[float('inf'), 1.0], delta=[0.0, 0.0]))
    assert math.isinf(back.ranges[0]) and back.ranges[1] == 1.0


def test_episode_event_roundtrip():
    from uav_interfaces.msg import EpisodeEvent

    msg = EpisodeEvent(
        episode=3,
        step=2**40,
        reward=-201.5,
        reward_goal=0.0,
        reward_collision=-200.0,
        reward_stability=-0.5,
        reward_smoothness=-1.25,
        reward_progress=0.25,
        collision=True,
        goal_reached=False,
        terminated=False,
        truncated=True,
        distance_to_goal=12.5,
        collisions=2,
    )
    back = roundtrip(msg)
    assert back.episode == 3 and back.step == 2**40 and back.collisions == 2
    assert back.reward == pytest.approx(-201.5) and back.reward_collision == pytest.approx(-200.0)
    assert back.collision and back.truncated and not back.terminated and not back.goal_reached
    assert back.distance_to_goal == pytest.approx(12.5)


def test_agent_step_roundtrip():
    from uav_interfaces.msg import AgentStep

    obs = [0.5] * 726
    msg = AgentStep(
        step=7, episode=1, policy_version=4, observation=obs, action=[0.1, -0.2, 0.0, 0.3], log_prob=-1.5, value=2.25
    )
    back = roundtrip(msg)
    assert back.step == 7 and back.episode == 1 and back.policy_version == 4
    assert len(back.observation) == 726 and list(back.action) == pytest.approx([0.1, -0.2, 0.0, 0.3])
    assert back.log_prob == pytest.approx(-1.5) and back.value == pytest.approx(2.25)


def test_policy_weights_roundtrip():
    from uav_interfaces.msg import PolicyWeights

    blob = bytes(range(256)) * 40
    msg = PolicyWeights(
        version=9, variant='gru_delta', format='safetensors', metadata_json='{"obs_dim": 726}', data=blob
    )
    back = roundtrip(msg)
    assert back.version == 9 and back.variant == 'gru_delta' and back.format == 'safetensors'
    assert back.metadata_json == '{"obs_dim": 726}'
    assert bytes(back.data) == blob


def test_services_roundtrip():
    from uav_interfaces.srv import ResetEpisode, StepSim

    req = roundtrip(StepSim.Request(step=41))
    assert req.step == 41
    res = roundtrip(StepSim.Response(success=True, step=42, message='ok'))
    assert res.success and res.step == 42 and res.message == 'ok'
    req = roundtrip(ResetEpisode.Request(seed=1234, use_seed=True))
    assert req.seed == 1234 and req.use_seed
    res = roundtrip(ResetEpisode.Response(success=True, episode=5, message=''))
    assert res.success and res.episode == 5


def test_contract_fields():
    """The fields docs/design.md section 3 names for each interface (contract) are present with their types."""
    from uav_interfaces.msg import AgentStep, EpisodeEvent, PolicyWeights, ScanDelta

    expect = {
        ScanDelta: {
            'header': 'std_msgs/Header',
            'angle_min': 'float',
            'angle_increment': 'float',
            'range_min': 'float',
            'range_max': 'float',
            'ranges': 'sequence<float>',
            'delta': 'sequence<float>',
            'ego_motion': 'geometry_msgs/Pose2D',
            'dt': 'float',
        },
        EpisodeEvent: {
            'header': 'std_msgs/Header',
            'episode': 'uint32',
            'step': 'uint64',
            'reward': 'float',
            'reward_goal': 'float',
            'reward_collision': 'float',
            'reward_stability': 'float',
            'reward_smoothness': 'float',
            'reward_progress': 'float',
            'collision': 'boolean',
            'goal_reached': 'boolean',
            'terminated': 'boolean',
            'truncated': 'boolean',
            'distance_to_goal': 'float',
            'collisions': 'uint32',
        },
        AgentStep: {
            'header': 'std_msgs/Header',
            'step': 'uint64',
            'episode': 'uint32',
            'policy_version': 'uint32',
            'observation': 'sequence<float>',
            'action': 'sequence<float>',
            'log_prob': 'float',
            'value': 'float',
        },
        PolicyWeights: {
            'version': 'uint32',
            'variant': 'string',
            'format': 'string',
            'metadata_json': 'string',
            'data': 'sequence<uint8>',
        },
    }
    for cls, fields in expect.items():
        got = cls.get_fields_and_field_types()
        for name, typ in fields.items():
            assert got.get(name) == typ, f'{cls.__name__}.{name}: {got.get(name)} != {typ}'
