"""launch/*.launch.py: generated from uav_bringup.profiles, valid Python, each a call of the one helper
(uav_bringup.launch_description), and (run against tiny stand-in `launch` / `launch_ros` modules that record the
actions, since launch_ros is no wheel) they declare the profile's options and produce exactly the profile's
nodes, parameters and remappings."""

import ast
import runpy
import sys
import types
from pathlib import Path

import pytest

from uav_bringup import profiles

LAUNCH_DIR = Path(__file__).resolve().parents[1] / 'launch'


def test_checked_in_launch_files_equal_the_generator_output(tmp_path):
    assert sorted(p.name for p in LAUNCH_DIR.glob('*.launch.py')) == sorted(f'{n}.launch.py' for n in profiles.PROFILES)
    for name in profiles.PROFILES:
        assert (LAUNCH_DIR / f'{name}.launch.py').read_text() == profiles.launch_file_text(name), (
            f'launch/{name}.launch.py is stale: run `python -m uav_bringup.profiles --write-launch`'
        )
    # the generator writes the same text, and --check agrees
    assert profiles.main(['--write-launch', str(tmp_path)]) == 0
    for name in profiles.PROFILES:
        assert (tmp_path / f'{name}.launch.py').read_text() == profiles.launch_file_text(name)
    assert profiles.main(['--write-launch', str(tmp_path), '--check']) == 0
    (tmp_path / 'fly.launch.py').write_text('# edited\n')
    assert profiles.main(['--write-launch', str(tmp_path), '--check']) == 1


@pytest.mark.parametrize('name', list(profiles.PROFILES))
def test_launch_file_is_python_with_generate_launch_description(name):
    tree = ast.parse((LAUNCH_DIR / f'{name}.launch.py').read_text())
    funcs = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
    assert funcs == {'generate_launch_description'}
    imported = {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    assert imported == {'uav_bringup.launch_description'}


# ---------------------------------------------------------------------------- stand-in launch modules


class Recorded:
    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


class LaunchDescription(Recorded):
    @property
    def entities(self):
        return self.args[0]


class DeclareLaunchArgument(Recorded):
    @property
    def name(self):
        return self.args[0]


class OpaqueFunction(Recorded):
    pass


class Shutdown(Recorded):
    pass


class Node(Recorded):
    pass


class LaunchConfiguration:
    def __init__(self, name):
        self.name = name

    def perform(self, context):
        return context.launch_configurations[self.name]


class Context:
    def __init__(self, configurations):
        self.launch_configurations = configurations


@pytest.fixture
def fake_launch(monkeypatch):
    mods = {
        'launch': dict(LaunchDescription=LaunchDescription),
        'launch.actions': dict(
            DeclareLaunchArgument=DeclareLaunchArgument, OpaqueFunction=OpaqueFunction, Shutdown=Shutdown
        ),
        'launch.substitutions': dict(LaunchConfiguration=LaunchConfiguration),
        'launch_ros': {},
        'launch_ros.actions': dict(Node=Node),
    }
    for mod_name, attrs in mods.items():
        mod = types.ModuleType(mod_name)
        mod.__dict__.update(attrs)
        monkeypatch.setitem(sys.modules, mod_name, mod)
    monkeypatch.delitem(sys.modules, 'uav_bringup.launch_description', raising=False)  # imported over the stand-ins


def run_launch(name, **arguments):
    """Declared arguments, and the Node actions for `ros2 launch uav_bringup NAME.launch.py k:=v ...`."""
    ns = runpy.run_path(str(LAUNCH_DIR / f'{name}.launch.py'))
    ld = ns['generate_launch_description']()
    declared = [e for e in ld.entities if isinstance(e, DeclareLaunchArgument)]
    opaque = [e for e in ld.entities if isinstance(e, OpaqueFunction)]
    assert len(opaque) == 1
    config = {d.name: d.kwargs['default_value'] for d in declared}  # what launch does with defaults
    unknown = set(arguments) - set(config)
    assert not unknown, f'not declared: {unknown}'
    config.update(arguments)
    nodes = opaque[0].kwargs['function'](Context(config))
    return declared, nodes


def as_node(spec, respawn=False, stop_on_exit=False):
    extra = {'respawn': True, 'respawn_delay': 2.0} if respawn and not spec.ends_run else {}
    if spec.ends_run or (stop_on_exit and not respawn):
        extra = {'on_exit': Shutdown}
    return dict(
        package=spec.package,
        executable=spec.executable,
        name=spec.name,
        namespace=spec.namespace or None,
        parameters=[spec.parameters],
        remappings=list(spec.remappings),
        arguments=spec.arguments,
        output='screen',
        **extra,
    )


def normalized(node):
    kw = dict(node.kwargs)
    if 'on_exit' in kw:
        assert isinstance(kw['on_exit'], Shutdown)
        kw['on_exit'] = Shutdown
    return kw


CASES = [
    ('fly', {}, {}),
    ('fly', {'namespace': 'uav1', 'seed': '5', 'clock': 'lockstep', 'record': 'true', 'instance': '1'}, {}),
    ('mavlink', {'fcu_url': 'serial:///dev/ttyACM0:921600', 'policy': 'lstm'}, {}),
    ('train', {}, {}),
    ('train', {'sims': '3', 'sim_offset': '1', 'total_sims': '6', 'variant': 'lstm', 'respawn': 'true'}, {}),
    ('replay', {'bag': 'runs/a/bag', 'replay_args': '--rate 2 --loop'}, {}),
    ('fly', {'overrides': 'sim.lidar_noise_std=0.03 policy.policy=gru'}, {}),
    ('fly', {'stop_on_exit': 'true'}, {}),
    ('replay', {'bag': 'runs/a/bag', 'respawn': 'true'}, {}),
]


@pytest.mark.parametrize('name,arguments,_', CASES)
def test_launch_file_builds_the_profile_nodes(fake_launch, name, arguments, _):
    declared, nodes = run_launch(name, **arguments)
    pdef = profiles.profile_def(name)
    # one launch argument per profile option (same default), plus respawn, stop_on_exit and overrides
    assert [d.name for d in declared] == [o.name for o in pdef.options] + ['respawn', 'stop_on_exit', 'overrides']
    for d, opt in zip(declared, pdef.options):
        assert d.kwargs['default_value'] == opt.launch_default()
        assert d.kwargs['description'] == opt.help
        if opt.choices:
            assert d.kwargs['choices'] == [str(c) for c in opt.choices]
    args = dict(arguments)
    respawn = args.pop('respawn', 'false') == 'true'
    stop_on_exit = args.pop('stop_on_exit', 'false') == 'true'
    overrides = args.pop('overrides', '').split()
    expected = profiles.build(name, args, overrides)
    assert [normalized(n) for n in nodes] == [as_node(s, respawn, stop_on_exit) for s in expected.nodes]
    if name == 'fly' and not stop_on_exit:  # a node that exits leaves the sim running, as under `up`
        assert all('on_exit' not in n.kwargs for n in nodes)
    assert len({(n.kwargs['namespace'], n.kwargs['name']) for n in nodes}) == len(nodes)


def test_launch_train_matches_up_train(fake_launch):
    _, nodes = run_launch('train', sims='4')
    by_name = {((n.kwargs['namespace'] or '') + '/' + n.kwargs['name']).strip('/'): n.kwargs for n in nodes}
    assert by_name['uav3/sim']['parameters'] == [
        {
            'world': 'corridor',
            'layout': -1,
            'seed': 3,
            'clock_mode': 'lockstep',
            'mavlink_instance': 3,
            'mavlink_local_port': 14583,
            'mavlink_remote_port': 14543,
            'lockstep_timeout': 5.0,
        }
    ]
    assert by_name['uav3/policy']['remappings'] == [('/clock', '/uav3/clock'), ('agent/policy', '/agent/policy')]
    assert by_name['trainer']['parameters'][0]['namespaces'] == ['/uav0', '/uav1', '/uav2', '/uav3']
    assert by_name['trainer']['namespace'] is None


def test_bad_launch_argument_is_a_clear_error(fake_launch):
    with pytest.raises(profiles.ProfileError, match='option sims'):
        run_launch('train', sims='many')
    with pytest.raises(profiles.ProfileError, match='needs a bag'):
        run_launch('replay')
