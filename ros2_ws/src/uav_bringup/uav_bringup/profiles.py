"""The node sets of deltanav, described once.

Each profile (``fly``, ``mavlink``, ``train``, ``replay``) is a list of :class:`NodeSpec` (package,
executable, node name, namespace, parameters, remappings, arguments) built from a few typed profile
options (:class:`Option`). Two consumers read this one description:

* ``uav_bringup.supervisor`` (behind ``./deltanav up PROFILE``) starts each node as a supervised process
  ``install/<pkg>/lib/<pkg>/<exe> [arguments] --ros-args -r __node:=NAME -r __ns:=/NS -p k:=v -r a:=b``;
* the launch files ``launch/<profile>.launch.py`` (for ``ros2 launch`` on a full ROS 2 install) are
  GENERATED from it: ``python -m uav_bringup.profiles --write-launch``. Each is a documented call of
  :func:`uav_bringup.launch_description.profile_launch_description`, which declares one launch argument per
  profile option and builds the ``launch_ros`` Node actions from :func:`build` at launch time, so
  ``./deltanav up train --sims 4`` and ``ros2 launch uav_bringup train.launch.py sims:=4`` start the same
  nodes with the same parameters and remappings. A test keeps the checked-in files equal to the output.

Plain Python, no rclpy / launch import (the design's rule of the house).

Conventions (change them here, and only here):

* MAVLink: vehicle instance ``i`` uses PX4 SITL's offboard port pair: the sim binds
  ``127.0.0.1:14580+i`` and sends to ``14540+i``; the bridge's ``fcu_url`` is
  ``udp://127.0.0.1:14540+i@127.0.0.1:14580+i`` (loopback only). The sim gets ``mavlink_instance`` and the ports as parameters
  ``mavlink_local_port`` / ``mavlink_remote_port`` (see :data:`SIM_PORT_PARAMS`).
* ``train``: vehicle ``k`` lives in namespace ``uav<k>`` with instance ``k`` and seed ``seed+k``; its
  policy (``policy: topic:<variant>``) holds until the trainer's weights arrive, then samples its actions
  (``deterministic: false``); in lockstep every node of
  ``uav<k>`` remaps ``/clock`` to ``/uav<k>/clock`` (each sim has its own clock); the policies' relative
  ``agent/policy`` is remapped to the trainer's ``/agent/policy``; the trainer (root namespace, wall clock)
  gets the list of namespaces as parameter ``namespaces``.
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import importlib
import json
import os
import re
import shlex
import sys
from dataclasses import dataclass, field
from typing import Any, Callable

# --------------------------------------------------------------------------------------- constants

PX4_OFFBOARD_LOCAL_PORT = 14580  # PX4 SITL udp_offboard_port_local = 14580 + instance (the sim binds it)
PX4_OFFBOARD_REMOTE_PORT = 14540  # PX4 SITL udp_offboard_port_remote = 14540 + instance (the bridge binds it)
MAX_INSTANCES = PX4_OFFBOARD_LOCAL_PORT - PX4_OFFBOARD_REMOTE_PORT  # 40: beyond, the two port ranges overlap
SIM_PORT_PARAMS = ('mavlink_local_port', 'mavlink_remote_port')
TRAIN_LOCKSTEP_TIMEOUT = 5.0  # s: train profile's sim_node lockstep_timeout (a missed step is a misaligned reward)
# s of wall time the delta and policy nodes wait for the odometry of a scan's instant in lockstep (default 0.05):
# the sim is paused until the policy answers, so the odometry will come; falling back to an older pose after a
# short wait made lockstep runs differ from one another on a busy machine
LOCKSTEP_MAX_WAIT = 1.0
DEFAULT_FCU_URL = (
    'udp://127.0.0.1:14540@127.0.0.1:14557'  # MAVROS's px4.launch default for PX4 SITL, bound to loopback only
)
VARIANTS = ('gru_delta', 'gru', 'lstm')
WORLDS = ('corridor', 'tunnel')
CLOCKS = ('realtime', 'lockstep')

_NAME_RE = re.compile(r'^[A-Za-z][A-Za-z0-9_]*$')
_NS_RE = re.compile(r'^([A-Za-z][A-Za-z0-9_]*)(/[A-Za-z][A-Za-z0-9_]*)*$')


class ProfileError(ValueError):
    """A bad profile name, option value or override (the message says which and why)."""


# --------------------------------------------------------------------------------------- node spec


@dataclass
class NodeSpec:
    """One node of a profile: what ``ros2 run`` / a launch_ros ``Node`` needs.

    ``namespace`` is relative without a leading slash (``''`` = root, ``'uav0'``); ``remappings`` are
    ``(from, to)`` pairs; ``arguments`` go before ``--ros-args``. ``ends_run``: when this node exits with
    status 0 the whole set has done its job (trainer finished, bag played) and stops with status 0.
    """

    package: str
    executable: str
    name: str
    namespace: str = ''
    parameters: dict[str, Any] = field(default_factory=dict)
    remappings: list[tuple[str, str]] = field(default_factory=list)
    arguments: list[str] = field(default_factory=list)
    ends_run: bool = False

    def __post_init__(self):
        if not _NAME_RE.match(self.name):
            raise ProfileError(f'bad node name {self.name!r}')
        self.namespace = self.namespace.strip('/')
        if self.namespace and not _NS_RE.match(self.namespace):
            raise ProfileError(f'bad namespace {self.namespace!r} for node {self.name!r}')
        self.remappings = [tuple(r) for r in self.remappings]
        self.arguments = [str(a) for a in self.arguments]

    @property
    def label(self) -> str:
        """``uav0/sim`` (or ``sim`` in the root namespace): how the supervisor names the node."""
        return f'{self.namespace}/{self.name}' if self.namespace else self.name

    @property
    def fully_qualified_name(self) -> str:
        return '/' + self.label

    @property
    def ros_namespace(self) -> str:
        return '/' + self.namespace

    def ros_args(self) -> list[str]:
        """``--ros-args ...`` as ``ros2 run`` / launch_ros would pass them."""
        out = ['--ros-args', '-r', f'__node:={self.name}', '-r', f'__ns:={self.ros_namespace}']
        for key, value in self.parameters.items():
            out += ['-p', f'{key}:={format_param_value(value)}']
        for src, dst in self.remappings:
            out += ['-r', f'{src}:={dst}']
        return out

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d['remappings'] = [list(r) for r in self.remappings]
        return d


@dataclass
class Profile:
    """A built profile: its name, the option values it was built with, and its nodes (start order)."""

    name: str
    options: dict[str, Any]
    nodes: list[NodeSpec]

    def node(self, label: str) -> NodeSpec:
        for n in self.nodes:
            if n.label == label:
                return n
        raise KeyError(label)

    def to_dict(self) -> dict:
        return {'profile': self.name, 'options': dict(self.options), 'nodes': [n.to_dict() for n in self.nodes]}


# ------------------------------------------------------------------------------------------ values

_YAML_SPECIAL = set(':{}[],&*#?|-<>=!%@`"\'\\ \t')


def format_param_value(value: Any) -> str:
    """A value for ``-p name:=VALUE`` (rcl parses it as YAML), keeping its type."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if value != value:
            return '.nan'
        if value in (float('inf'), float('-inf')):
            return '.inf' if value > 0 else '-.inf'
        text = repr(value)
        if 'e' in text and '.' not in text:  # YAML 1.1 floats need the dot: 1e-09 -> 1.0e-09
            text = text.replace('e', '.0e')
        return text
    if isinstance(value, str):
        if value and not (set(value) & _YAML_SPECIAL) and parse_value(value) == value:
            return value
        return "'" + value.replace("'", "''") + "'"
    if isinstance(value, (list, tuple)):
        items = [("'" + v.replace("'", "''") + "'") if isinstance(v, str) else format_param_value(v) for v in value]
        return '[' + ', '.join(items) + ']'
    raise ProfileError(f'unsupported parameter value {value!r} ({type(value).__name__})')


def parse_value(text: str) -> Any:
    """The typed value of a ``--set`` right-hand side: YAML rules (``3`` int, ``0.5`` float, ``true``,
    ``[a, b]`` list, anything else a string)."""
    try:
        import yaml

        value = yaml.safe_load(text) if text.strip() else ''
    except Exception:  # not YAML: keep the text
        return text
    if value is None:
        return text
    if isinstance(value, (bool, int, float, str)):
        return value
    if isinstance(value, list) and all(isinstance(v, (bool, int, float, str)) for v in value):
        return value
    return text


def _to_bool(text: str) -> bool:
    t = str(text).strip().lower()
    if t in ('1', 'true', 'yes', 'on'):
        return True
    if t in ('0', 'false', 'no', 'off'):
        return False
    raise ValueError(f'not a boolean: {text!r} (use true/false)')


# ----------------------------------------------------------------------------------------- options


@dataclass(frozen=True)
class Option:
    """A profile option: ``--flag-name`` for ``up``, ``name:=value`` for ``ros2 launch``."""

    name: str
    type: type
    default: Any
    help: str
    choices: tuple | None = None

    @property
    def flag(self) -> str:
        return '--' + self.name.replace('_', '-')

    def parse(self, text: Any) -> Any:
        """A launch-argument string (or an already typed value) to the option's type, checked."""
        if isinstance(text, self.type) and not (self.type is int and isinstance(text, bool)):
            value = text
        else:
            try:
                value = _to_bool(text) if self.type is bool else self.type(text)
            except (TypeError, ValueError) as exc:
                raise ProfileError(f'option {self.name}: {exc}') from None
        if self.choices and value not in self.choices:
            raise ProfileError(f'option {self.name}: {value!r} is not one of {", ".join(map(str, self.choices))}')
        return value

    def launch_default(self) -> str:
        if self.type is bool:
            return 'true' if self.default else 'false'
        return str(self.default)


def _opt_namespace(default=''):
    return Option('namespace', str, default, "the vehicle's namespace ('' = root; e.g. uav1)")


_OPT_WORLD = Option('world', str, 'corridor', 'sim world', WORLDS)
_OPT_LAYOUT = Option('layout', int, -1, 'obstacle layout (0-5; -1: a random one per episode, from the seed)')
_OPT_SEED = Option('seed', int, 0, 'sim seed (train: vehicle k gets seed+k)')
_OPT_POLICY = Option(
    'policy',
    str,
    'gru_delta',
    'policy_node policy: a shipped name (gru_delta, gru, lstm, baseline) or a checkpoint path',
)
_OPT_RECORD = Option('record', bool, False, 'also start the recorder (uav_bringup record)')
RECORD_TOPICS = (
    'scan scan_delta sim/ground_truth/odom sim/episode sim/episode_end sim/goal mavros/state mavros/local_position/odom '
    'mavros/setpoint_velocity/cmd_vel agent/step /clock'
)
REPLAY_INPUTS = 'scan mavros/local_position/odom mavros/state sim/goal sim/episode_end'
_OPT_RECORD_TOPICS = Option(
    'record_topics',
    str,
    RECORD_TOPICS,
    "what the recorder records (relative names resolve in the vehicle namespace; '-a' = all)",
)
_OPT_RECORD_OUTPUT = Option(
    'record_output', str, '', "recorder output bag (up: default runs/<name>/bag; '' = the recorder's default)"
)
_OPT_COMPOSE = Option(
    'compose',
    bool,
    False,
    "each vehicle's bridge, delta and policy in one process on one executor "
    "(uav_bringup container); default: a process each, so a dead policy leaves the bridge and the "
    "autopilot's failsafe to act",
)


def _validate_ns(ns: str) -> str:
    ns = ns.strip('/')
    if ns and not _NS_RE.match(ns):
        raise ProfileError(f'bad namespace {ns!r}')
    return ns


def fcu_url_for(instance: int) -> str:
    """The bridge's fcu_url for the sim of ``instance`` (PX4 SITL offboard port pair)."""
    return f'udp://127.0.0.1:{PX4_OFFBOARD_REMOTE_PORT + instance}@127.0.0.1:{PX4_OFFBOARD_LOCAL_PORT + instance}'  # loopback only


def _check_instance(i: int):
    if not 0 <= i < MAX_INSTANCES:
        raise ProfileError(
            f'MAVLink instance {i} out of range 0-{MAX_INSTANCES - 1} '
            f'(ports {PX4_OFFBOARD_REMOTE_PORT}+i and {PX4_OFFBOARD_LOCAL_PORT}+i must not overlap)'
        )


def _sim(ns, *, world, layout, seed, clock, instance, remap_clock=False) -> NodeSpec:
    _check_instance(instance)
    return NodeSpec(
        'uav_sim',
        'sim_node',
        'sim',
        ns,
        {
            'world': world,
            'layout': layout,
            'seed': seed,
            'clock_mode': clock,
            'mavlink_instance': instance,
            SIM_PORT_PARAMS[0]: PX4_OFFBOARD_LOCAL_PORT + instance,
            SIM_PORT_PARAMS[1]: PX4_OFFBOARD_REMOTE_PORT + instance,
        },
        _clock_remap(ns, remap_clock),
    )


def _clock_remap(ns, remap_clock):
    return [('/clock', f'/{ns}/clock')] if remap_clock and ns else []


def _recorder(o, ns) -> list[NodeSpec]:
    if not o['record']:
        return []
    args = (['-o', o['record_output']] if o['record_output'] else []) + shlex.split(o['record_topics'])
    if not args or args[-1] == o['record_output']:
        raise ProfileError('record_topics is empty (give topics, or -a for all)')
    return [NodeSpec('uav_bringup', 'record', 'recorder', ns, {}, [], args)]


# ---------------------------------------------------------------------------------------- profiles


def _timesync(clock: str) -> dict:
    """In lockstep the FCU's time is the sim time: pass it through so each pose is stamped with its own step."""
    return {'timesync_mode': 'PASSTHROUGH'} if clock == 'lockstep' else {}


def _odometry_wait(clock: str) -> dict:
    """In lockstep a scan waits for the odometry of its own instant (see LOCKSTEP_MAX_WAIT)."""
    return {'max_wait': LOCKSTEP_MAX_WAIT} if clock == 'lockstep' else {}


def _delta(ns: str, clock: str = 'realtime', remappings: list | None = None) -> NodeSpec:
    """The delta node of a vehicle, without use_sim_time in every clock mode: it reads no clock (its output carries
    its input's stamps, its wait for odometry runs on the wall clock), and /clock would cost it a callback per step.
    The remappings still name its vehicle's clock, for whoever sets use_sim_time on it."""
    return NodeSpec('lidar_delta', 'delta_node', 'delta', ns, _odometry_wait(clock), remappings or [])


def _build_fly(o) -> list[NodeSpec]:
    ns = _validate_ns(o['namespace'])
    st = {'use_sim_time': o['clock'] == 'lockstep'}
    return [
        _sim(ns, world=o['world'], layout=o['layout'], seed=o['seed'], clock=o['clock'], instance=o['instance']),
        NodeSpec(
            'offboard_bridge',
            'bridge_node',
            'bridge',
            ns,
            {'fcu_url': fcu_url_for(o['instance']), **st, **_timesync(o['clock'])},
        ),
        _delta(ns, o['clock']),
        NodeSpec(
            'ppo_gru_agent',
            'policy_node',
            'policy',
            ns,
            {'policy': o['policy'], 'world': o['world'], **st, **_odometry_wait(o['clock'])},
        ),
    ] + _recorder(o, ns)


def _build_mavlink(o) -> list[NodeSpec]:
    ns = _validate_ns(o['namespace'])
    return [
        NodeSpec('offboard_bridge', 'bridge_node', 'bridge', ns, {'fcu_url': o['fcu_url']}),
        NodeSpec('lidar_delta', 'delta_node', 'delta', ns),
        NodeSpec('ppo_gru_agent', 'policy_node', 'policy', ns, {'policy': o['policy']}),
    ] + _recorder(o, ns)


def _build_replay(o) -> list[NodeSpec]:
    if not o['bag']:
        raise ProfileError('profile replay needs a bag (--bag PATH / bag:=PATH)')
    ns = _validate_ns(o['namespace'])
    st = {'use_sim_time': True} if o['use_sim_time'] else {}
    # only the graph's inputs: a fly bag also holds scan_delta and the setpoints, which the nodes started here
    # publish themselves (relative names resolve in the namespace, as the recorder resolved them)
    topics = [
        '/' + '/'.join(x for x in (ns, t.strip('/')) if x) if not t.startswith('/') else t
        for t in shlex.split(o['replay_topics'])
    ]
    return [
        NodeSpec(
            'uav_bringup',
            'replay',
            'replay',
            ns,
            {},
            [],
            [o['bag']]
            + (['--topics', *topics] if topics else [])
            + (['--clock'] if o['use_sim_time'] else [])
            + shlex.split(o['replay_args']),
            ends_run=True,
        ),
        _delta(ns),  # at the replay's pace: no odometry wait of lockstep's length
        NodeSpec('ppo_gru_agent', 'policy_node', 'policy', ns, {'policy': o['policy'], **st}),
    ] + _recorder(o, ns)


def _build_train(o) -> list[NodeSpec]:
    n, first = o['sims'], o['sim_offset']
    if n < 0 or first < 0:
        raise ProfileError('sims and sim_offset must be >= 0')
    total = o['total_sims'] or first + n
    if total < first + n:
        raise ProfileError(f'total_sims {total} < sim_offset + sims = {first + n}')
    if n == 0 and not o['trainer']:
        raise ProfileError('nothing to start (sims 0 and no trainer)')
    if first + n > MAX_INSTANCES or total > MAX_INSTANCES:
        raise ProfileError(f'at most {MAX_INSTANCES} vehicles (MAVLink port pairs)')
    lockstep = o['clock'] == 'lockstep'
    st = {'use_sim_time': lockstep}
    with_delta = o['variant'] == 'gru_delta'
    nodes: list[NodeSpec] = []
    for k in range(first, first + n):
        ns = f'uav{k}'
        clk = _clock_remap(ns, lockstep)
        sim = _sim(
            ns,
            world=o['world'],
            layout=o['layout'],
            seed=o['seed'] + k,
            clock=o['clock'],
            instance=k,
            remap_clock=lockstep,
        )
        if lockstep:  # training data: the sim waits for the answer (a timed-out step would pair a reward with
            sim.parameters['lockstep_timeout'] = TRAIN_LOCKSTEP_TIMEOUT  # the wrong action); still counted
        nodes += [
            sim,
            NodeSpec(
                'offboard_bridge',
                'bridge_node',
                'bridge',
                ns,
                {'fcu_url': fcu_url_for(k), **st, **_timesync(o['clock'])},
                clk,
            ),
        ]
        if with_delta:
            nodes.append(_delta(ns, o['clock'], clk))
        nodes.append(
            NodeSpec(
                'ppo_gru_agent',
                'policy_node',
                'policy',
                ns,
                {
                    'policy': f"topic:{o['variant']}",
                    'world': o['world'],
                    'deterministic': False,
                    **st,
                    **_odometry_wait(o['clock']),
                },
                clk + [('agent/policy', '/agent/policy')],
            )
        )
    if o['trainer']:
        nodes.append(
            NodeSpec(
                'ppo_gru_agent',
                'trainer_node',
                'trainer',
                '',
                {'variant': o['variant'], 'seed': o['seed'], 'namespaces': [f'/uav{k}' for k in range(total)]},
                ends_run=True,
            )
        )
    return nodes


@dataclass(frozen=True)
class ProfileDef:
    name: str
    help: str
    options: tuple[Option, ...]
    builder: Callable[[dict], list[NodeSpec]]

    def option(self, name: str) -> Option:
        for opt in self.options:
            if opt.name == name:
                return opt
        raise KeyError(name)


PROFILES: dict[str, ProfileDef] = {
    p.name: p
    for p in (
        ProfileDef(
            'fly',
            'sim + bridge + delta + policy: one vehicle flies the shipped policy (the default graph)',
            (
                _opt_namespace(),
                _OPT_WORLD,
                _OPT_LAYOUT,
                _OPT_SEED,
                _OPT_POLICY,
                Option(
                    'clock', str, 'realtime', 'realtime (wall clock, 20 Hz) or lockstep (/clock, use_sim_time)', CLOCKS
                ),
                Option('instance', int, 0, 'MAVLink instance: sim on UDP 14580+i, bridge on 14540+i'),
                _OPT_RECORD,
                _OPT_RECORD_OUTPUT,
                _OPT_RECORD_TOPICS,
                _OPT_COMPOSE,
            ),
            _build_fly,
        ),
        ProfileDef(
            'mavlink',
            'bridge + delta + policy against an external autopilot (PX4 SITL or hardware) at fcu_url',
            (
                _opt_namespace(),
                Option(
                    'fcu_url',
                    str,
                    DEFAULT_FCU_URL,
                    'MAVLink endpoint of the autopilot (MAVROS syntax: udp://, serial://)',
                ),
                _OPT_POLICY,
                _OPT_RECORD,
                _OPT_RECORD_OUTPUT,
                _OPT_RECORD_TOPICS,
                _OPT_COMPOSE,
            ),
            _build_mavlink,
        ),
        ProfileDef(
            'train',
            'N sims in lockstep (namespaces uavK), a bridge (+delta) + policy each, one trainer over all',
            (
                Option('sims', int, 2, 'number of sims started here'),
                Option(
                    'sim_offset',
                    int,
                    0,
                    'index of the first sim here (namespaces uav<offset>...; spread over machines)',
                ),
                Option('total_sims', int, 0, "sims the trainer listens to, over all machines (0 = sim_offset + sims)"),
                Option('trainer', bool, True, 'start the trainer here'),
                Option('variant', str, 'gru_delta', 'model variant (delta nodes only for gru_delta)', VARIANTS),
                _OPT_WORLD,
                _OPT_LAYOUT,
                _OPT_SEED,
                Option('clock', str, 'lockstep', 'lockstep (as fast as the chain allows) or realtime', CLOCKS),
                _OPT_COMPOSE,
            ),
            _build_train,
        ),
        ProfileDef(
            'replay',
            'replay a recorded bag (scan, odometry) into delta + policy, no sim',
            (
                Option('bag', str, '', 'the bag to play (rosbag2 directory or file)'),
                _opt_namespace(),
                _OPT_POLICY,
                Option(
                    'use_sim_time', bool, False, 'the replay publishes /clock (--clock), delta and policy follow it'
                ),
                Option('replay_args', str, '', 'extra arguments for uav_bringup replay (one string, shell-split)'),
                Option(
                    'replay_topics',
                    str,
                    REPLAY_INPUTS,
                    "topics replayed (the graph's inputs; '' = every topic of the bag)",
                ),
                _OPT_RECORD,
                _OPT_RECORD_OUTPUT,
                _OPT_RECORD_TOPICS,
            ),
            _build_replay,
        ),
    )
}


def profile_def(name: str) -> ProfileDef:
    try:
        return PROFILES[name]
    except KeyError:
        raise ProfileError(f'unknown profile {name!r} (profiles: {", ".join(PROFILES)})') from None


def build(name: str, options: dict | None = None, overrides: list[str] | dict | None = None, **kwargs) -> Profile:
    """The nodes of profile ``name`` for the given options (defaults for the others).

    ``options`` / ``kwargs``: option values (typed, or strings as launch arguments give them).
    ``overrides``: ``['node.param=value', ...]`` (see :func:`apply_overrides`).
    """
    pdef = profile_def(name)
    given = dict(options or {}, **kwargs)
    unknown = sorted(set(given) - {o.name for o in pdef.options})
    if unknown:
        raise ProfileError(
            f'profile {name}: unknown option(s) {", ".join(unknown)} '
            f'(options: {", ".join(o.name for o in pdef.options)})'
        )
    values = {o.name: o.parse(given[o.name]) if o.name in given else copy.deepcopy(o.default) for o in pdef.options}
    nodes = pdef.builder(values)
    seen = set()
    for n in nodes:
        if n.label in seen:
            raise ProfileError(f'profile {name}: two nodes named {n.fully_qualified_name}')
        seen.add(n.label)
    prof = Profile(name, values, nodes)
    if overrides:
        apply_overrides(prof, overrides)
    check_parameters(prof)
    if values.get('compose'):
        prof.nodes = compose(prof.nodes)
    return prof


VEHICLE_SIDE = (('offboard_bridge', 'bridge_node'), ('lidar_delta', 'delta_node'), ('ppo_gru_agent', 'policy_node'))
"""The nodes a vehicle's companion computer runs; ``compose`` puts those of one namespace into one container."""
CONTAINER_NAME = 'vehicle'


def compose(nodes: list[NodeSpec]) -> list[NodeSpec]:
    """The vehicle-side nodes of each namespace as one ``uav_bringup container`` (in the place of the first of
    them), each with the command line it has alone; the other nodes as they are."""
    from .container import node_argument

    out: list[NodeSpec] = []
    containers: dict[str, NodeSpec] = {}
    for n in nodes:
        if (n.package, n.executable) not in VEHICLE_SIDE:
            out.append(n)
            continue
        if n.namespace not in containers:
            containers[n.namespace] = NodeSpec('uav_bringup', 'container', CONTAINER_NAME, n.namespace)
            out.append(containers[n.namespace])
        containers[n.namespace].arguments += [
            '--node',
            node_argument(n.package, n.executable, n.arguments + n.ros_args()),
        ]
    return out


def declared_parameters(package: str, executable: str):
    """The parameters ``executable`` of ``package`` declares (``<package>.parameters.NODES``), or None when the
    package does not describe them."""
    try:
        module = importlib.import_module(f'{package}.parameters')
    except ImportError:
        return None
    return getattr(module, 'NODES', {}).get(executable)


def check_parameters(profile: Profile) -> None:
    """Every node gets only parameters it declares, with values it accepts: a mistyped name or a refused value is
    a ProfileError before any node starts (an integer for a double parameter is passed as a float)."""
    from uav_common.parameters import ConfigError, check_parameters as check

    for n in profile.nodes:
        declared = declared_parameters(n.package, n.executable)
        if declared is None:
            continue
        try:
            n.parameters = check(f'{n.label} ({n.package} {n.executable})', declared, n.parameters)
        except ConfigError as exc:
            raise ProfileError(str(exc)) from None


def build_from_launch(name: str, values: dict[str, str], overrides: str = '') -> Profile:
    """:func:`build` from launch-argument strings (what the launch files call)."""
    return build(name, dict(values), shlex.split(overrides or ''))


def apply_overrides(profile: Profile, overrides: list[str] | dict) -> Profile:
    """Set parameters: ``NODE.param=value`` where NODE is a node's label (``uav0/sim``) or its bare
    name (``sim``: every node of that name, in every namespace); value is parsed as YAML (``3``,
    ``0.5``, ``true``, ``[a, b]``, else a string)."""
    items = overrides.items() if isinstance(overrides, dict) else [_split_override(o) for o in overrides]
    for key, value in items:
        node_key, _, param = key.rpartition('.')
        if not node_key or not param:
            raise ProfileError(
                f'override {key!r}: expected NODE.param=value (NODE: a node name such as sim or uav0/sim)'
            )
        node_key = node_key.strip('/')
        matched = [n for n in profile.nodes if node_key in (n.label, n.name)]
        if not matched:
            raise ProfileError(
                f'override {key!r}: no node {node_key!r} in profile {profile.name} '
                f'(nodes: {", ".join(n.label for n in profile.nodes)})'
            )
        for n in matched:
            n.parameters[param] = parse_value(value) if isinstance(value, str) else value
    return profile


def _split_override(text: str) -> tuple[str, str]:
    key, sep, value = text.partition('=')
    if not sep:
        raise ProfileError(f'override {text!r}: expected NODE.param=value')
    return key.strip(), value


# ------------------------------------------------------------------------------------ launch files

# Launch arguments of every profile after its options: (name, default, description, choices).
LAUNCH_EXTRA_ARGUMENTS = (
    ('respawn', 'false', 'restart nodes that exit (like `up --restart always`)', ('true', 'false')),
    (
        'stop_on_exit',
        'false',
        'end the launch when a node exits (like `up --stop-on-exit`; false: the others keep running)',
        ('true', 'false'),
    ),
    ('overrides', '', "parameter overrides 'NODE.param=value ...' (like `up --set`)", None),
)


def launch_arguments(name: str) -> list[tuple[str, str, str, tuple[str, ...] | None]]:
    """The launch arguments of profile ``name``: its options, then :data:`LAUNCH_EXTRA_ARGUMENTS`."""
    return [
        (o.name, o.launch_default(), o.help, tuple(str(c) for c in o.choices) if o.choices else None)
        for o in profile_def(name).options
    ] + list(LAUNCH_EXTRA_ARGUMENTS)


_LAUNCH_TEMPLATE = '''\
# GENERATED from uav_bringup/profiles.py by `python -m uav_bringup.profiles --write-launch`: do not edit.
"""ros2 launch uav_bringup {name}.launch.py [ARG:=VALUE ...]

Profile `{name}`: {help}.
The same node set as `./deltanav up {name}` (both come from uav_bringup.profiles). The arguments:
`ros2 launch uav_bringup {name}.launch.py --show-args`; the nodes: `python -m uav_bringup.profiles --show {name}`.
"""

from uav_bringup.launch_description import profile_launch_description


def generate_launch_description():
    return profile_launch_description({name!r})
'''


def launch_file_text(name: str) -> str:
    """The generated ``launch/<name>.launch.py``."""
    return _LAUNCH_TEMPLATE.format(name=name, help=profile_def(name).help)


def source_launch_dir() -> str | None:
    """``ros2_ws/src/uav_bringup/launch`` when this module runs from (a symlink into) the source tree."""
    pkg_root = os.path.dirname(os.path.dirname(os.path.realpath(__file__)))
    if os.path.isfile(os.path.join(pkg_root, 'setup.py')) and os.path.isfile(os.path.join(pkg_root, 'package.xml')):
        return os.path.join(pkg_root, 'launch')
    return None


def write_launch_files(directory: str | None = None, check: bool = False) -> list[str]:
    """Write (or with ``check``, compare) every profile's launch file; returns the paths that differ."""
    directory = directory or source_launch_dir()
    if not directory:
        raise ProfileError('cannot locate the source launch directory; pass --write-launch DIR')
    os.makedirs(directory, exist_ok=True)
    differ = []
    for name in PROFILES:
        path = os.path.join(directory, f'{name}.launch.py')
        text = launch_file_text(name)
        try:
            with open(path, encoding='utf-8') as f:
                old = f.read()
        except OSError:
            old = None
        if old != text:
            differ.append(path)
            if not check:
                with open(path, 'w', encoding='utf-8') as f:
                    f.write(text)
    return differ


# ---------------------------------------------------------------------------------------------- CLI


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog='python -m uav_bringup.profiles',
        description='List/show deltanav profiles; generate launch/*.launch.py from them.',
    )
    ap.add_argument(
        '--write-launch',
        nargs='?',
        const='',
        metavar='DIR',
        help='(re)generate the launch files (default: the source tree of uav_bringup)',
    )
    ap.add_argument('--check', action='store_true', help='with --write-launch: only report stale files (exit 1)')
    ap.add_argument('--show', metavar='PROFILE', help='print the nodes of PROFILE as JSON')
    ap.add_argument('--option', action='append', default=[], metavar='NAME=VALUE', help='option for --show')
    ap.add_argument('--set', action='append', default=[], metavar='NODE.param=VALUE', help='override for --show')
    args = ap.parse_args(argv)
    try:
        if args.write_launch is not None:
            differ = write_launch_files(args.write_launch or None, check=args.check)
            verb = 'stale' if args.check else 'written'
            for p in differ:
                print(f'{verb}: {p}')
            if not differ:
                print('launch files up to date')
            return 1 if (args.check and differ) else 0
        if args.show:
            opts = dict(_split_override(o) for o in args.option)
            print(json.dumps(build(args.show, opts, args.set).to_dict(), indent=2))
            return 0
    except ProfileError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    for p in PROFILES.values():
        print(f'{p.name:8s} {p.help}')
        for o in p.options:
            print(f'    {o.flag:18s} {o.help} (default: {o.default!r})')
    return 0


if __name__ == '__main__':
    sys.exit(main())
