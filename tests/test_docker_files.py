"""docker/: what can be checked without a Docker engine (none runs on these machines).

The Dockerfile parses (a small instruction parser), is based on the official ros:jazzy-ros-base image,
copies only paths that exist and that .dockerignore lets through, names only workspace packages that
exist, and pins the same pip versions as the host venv; compose.yaml loads, and each service runs an
existing launch file with declared, valid arguments; the train services spread the vehicles without
overlapping namespaces or MAVLink ports and the trainer listens to all of them.
"""

import fnmatch
import json
import os
import re
import shlex
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
DOCKER = ROOT / 'docker'
SRC = ROOT / 'ros2_ws' / 'src'
sys.path.insert(0, str(SRC / 'uav_bringup'))

from uav_bringup import profiles  # noqa: E402

INSTRUCTIONS = {
    'FROM',
    'RUN',
    'CMD',
    'LABEL',
    'EXPOSE',
    'ENV',
    'ADD',
    'COPY',
    'ENTRYPOINT',
    'VOLUME',
    'USER',
    'WORKDIR',
    'ARG',
    'ONBUILD',
    'STOPSIGNAL',
    'HEALTHCHECK',
    'SHELL',
    'MAINTAINER',
}


def parse_dockerfile(text: str) -> list[tuple[int, str, str]]:
    """(line number, INSTRUCTION, arguments) with continuation lines joined and comments dropped."""
    out, buf, start = [], '', None
    for no, line in enumerate(text.splitlines(), 1):
        stripped = line.strip()
        if not buf and (not stripped or stripped.startswith('#')):
            continue
        if buf and stripped.startswith('#'):  # comment lines inside a continuation are removed
            continue
        if start is None:
            start = no
        if line.rstrip().endswith('\\'):
            buf += line.rstrip()[:-1] + ' '
            continue
        buf += line
        word, _, rest = buf.strip().partition(' ')
        out.append((start, word.upper(), rest.strip()))
        buf, start = '', None
    assert not buf, 'Dockerfile ends inside a continuation line'
    return out


@pytest.fixture(scope='module')
def dockerfile():
    return parse_dockerfile((DOCKER / 'Dockerfile').read_text())


def ws_packages() -> set[str]:
    names = set()
    for xml in SRC.glob('*/package.xml'):
        m = re.search(r'<name>\s*([^<\s]+)\s*</name>', xml.read_text())
        names.add(m.group(1))
    return names


def test_dockerfile_parses_and_uses_the_official_jazzy_image(dockerfile):
    for no, word, rest in dockerfile:
        assert word in INSTRUCTIONS, f'line {no}: unknown instruction {word}'
        assert word == word.upper()
    words = [w for _, w, _ in dockerfile]
    first = next(w for w in words if w != 'ARG')
    assert first == 'FROM'
    froms = [rest for _, w, rest in dockerfile if w == 'FROM']
    assert froms == ['ros:jazzy-ros-base']
    for word in ('ENTRYPOINT', 'CMD', 'SHELL'):
        rest = [r for _, w, r in dockerfile if w == word]
        assert len(rest) == 1, word
        assert isinstance(json.loads(rest[0]), list), f'{word} should be in exec (JSON) form'
    cmd = json.loads(next(r for _, w, r in dockerfile if w == 'CMD'))
    assert cmd == ['ros2', 'launch', 'uav_bringup', 'fly.launch.py']
    assert (SRC / 'uav_bringup' / 'launch' / 'fly.launch.py').is_file()


def dockerignored(rel: str, patterns: list[str]) -> bool:
    """Docker's rule, simplified: the last pattern that matches the path or one of its parents wins."""
    parts = rel.strip('/').split('/')
    candidates = ['/'.join(parts[:i]) for i in range(1, len(parts) + 1)]
    excluded = False
    for pat in patterns:
        neg = pat.startswith('!')
        pat = pat[1:] if neg else pat
        pat = pat.strip('/')
        hit = any(
            fnmatch.fnmatchcase(c, pat) or (pat.startswith('**/') and fnmatch.fnmatchcase(c.split('/')[-1], pat[3:]))
            for c in candidates
        )
        if hit:
            excluded = not neg
    return excluded


def test_copy_sources_exist_and_are_not_dockerignored(dockerfile):
    patterns = [
        ln.strip()
        for ln in (ROOT / '.dockerignore').read_text().splitlines()
        if ln.strip() and not ln.strip().startswith('#')
    ]
    copies = [(no, shlex.split(rest)) for no, w, rest in dockerfile if w in ('COPY', 'ADD')]
    assert copies
    for no, args in copies:
        args = [a for a in args if not a.startswith('--')]
        assert len(args) >= 2, f'line {no}: COPY needs a source and a destination'
        for src in args[:-1]:
            assert (ROOT / src).exists(), f'line {no}: COPY source {src} does not exist'
            assert not dockerignored(src, patterns), f'line {no}: {src} is excluded by .dockerignore'
            if (ROOT / src).is_file():
                continue
            # a directory: the files the build needs inside it are not excluded either
            for f in ('uav_bringup/package.xml', 'uav_bringup/launch/fly.launch.py'):
                if (ROOT / src / f).exists():
                    assert not dockerignored(f'{src.rstrip("/")}/{f}', patterns)
    for heavy in ('.venv', 'ros2_ws/build', 'ros2_ws/install', 'ros2_ws/log', 'runs', '.git'):
        assert dockerignored(heavy, patterns), f'.dockerignore should exclude {heavy}'


def test_named_workspace_packages_exist_and_apt_names_are_jazzy(dockerfile):
    runs = ' '.join(rest for _, w, rest in dockerfile if w == 'RUN')
    pkgs = ws_packages()
    named = re.findall(r'--packages-(?:skip|select|up-to|ignore)\s+([A-Za-z0-9_ ]+?)(?:\)|;|&|$)', runs)
    named = {n for group in named for n in group.split()}
    assert 'mavros_msgs' in named  # the REAL_MAVROS_MSGS switch
    assert named <= pkgs, f'not in ros2_ws/src: {named - pkgs}'
    distros = set(re.findall(r'\bros-([a-z]+)-[a-z0-9-]+', runs))
    assert distros == {'jazzy'}, f'apt packages of another distro: {distros}'
    # each workspace package's ROS dependencies come from the image (apt) or the workspace itself
    apt = {m.replace('-', '_') for m in re.findall(r'\bros-jazzy-([a-z0-9-]+)', runs)}
    base = {
        'rclpy',
        'std_msgs',
        'builtin_interfaces',
        'rcl_interfaces',
        'ament_cmake',
        'rosidl_default_runtime',
        'ament_cmake_pytest',
        'launch',
    }  # in ros-base (rclpy's own dependencies, and ros_core's launch)
    for xml in SRC.glob('*/package.xml'):
        for dep in re.findall(r'<(?:exec_|build_|build_export_)?depend>\s*([^<\s]+)\s*<', xml.read_text()):
            if dep.startswith('python3'):
                continue
            assert dep in pkgs | apt | base, f'{xml.parent.name} depends on {dep}: not installed by the Dockerfile'


def requirement_pins(path: Path) -> dict[str, str]:
    pins = {}
    for line in path.read_text().splitlines():
        line = line.split('#', 1)[0].strip()
        m = re.match(r'^([A-Za-z0-9_.-]+)==([^\s;]+)$', line)
        if m:
            pins[m.group(1).lower().replace('_', '-')] = m.group(2)
    return pins


def test_pip_requirements_match_the_host_venv(dockerfile):
    copies = ' '.join(rest for _, w, rest in dockerfile if w == 'COPY')
    assert 'docker/requirements.txt' in copies
    image = requirement_pins(DOCKER / 'requirements.txt')
    host = requirement_pins(ROOT / 'tools' / 'requirements.txt')
    for need in ('pybullet', 'numba', 'pymavlink', 'gymnasium', 'safetensors', 'rosbags'):
        assert need in image, f'{need} missing from docker/requirements.txt'
    for name, version in image.items():
        if name in host:
            assert version == host[name], f'{name}: image {version}, host venv {host[name]}'
    torch_arg = next(rest for _, w, rest in dockerfile if w == 'ARG' and rest.startswith('TORCH_VERSION='))
    assert torch_arg.split('=', 1)[1] == host['torch']
    assert re.search(r'numpy[^\n]*<\s*2', (DOCKER / 'requirements.txt').read_text())


def test_entrypoint_sources_the_install():
    ep = DOCKER / 'entrypoint.sh'
    assert os.access(ep, os.X_OK)
    text = ep.read_text()
    assert text.startswith('#!/bin/bash') and 'exec "$@"' in text
    assert '/opt/ros/' in text and '/opt/deltanav/ros2_ws/install/setup.bash' in text


# ----------------------------------------------------------------------------------------- compose


@pytest.fixture(scope='module')
def compose():
    return yaml.safe_load((DOCKER / 'compose.yaml').read_text())


def launch_of(service) -> tuple[str, dict]:
    cmd = service['command']
    cmd = shlex.split(cmd) if isinstance(cmd, str) else list(cmd)
    assert cmd[:3] == ['ros2', 'launch', 'uav_bringup'], cmd
    assert cmd[3].endswith('.launch.py')
    args = dict(a.split(':=', 1) for a in cmd[4:])
    return cmd[3][: -len('.launch.py')], args


def test_compose_services_run_existing_launch_files_with_valid_arguments(compose):
    services = compose['services']
    assert {'fly', 'trainer'} <= set(services) and sum(1 for s in services if s.startswith('sims')) >= 2
    domains = set()
    for name, svc in services.items():
        build = svc['build']
        assert (DOCKER / build['context']).resolve() == ROOT
        assert (ROOT / build['dockerfile']).is_file()
        assert svc.get('network_mode') == 'host' or svc.get('networks'), name
        domains.add(str(svc['environment']['ROS_DOMAIN_ID']))
        profile, args = launch_of(svc)
        assert profile in profiles.PROFILES and (SRC / 'uav_bringup' / 'launch' / f'{profile}.launch.py').is_file()
        declared = {o.name for o in profiles.profile_def(profile).options} | {'respawn', 'overrides'}
        assert set(args) <= declared, f'{name}: undeclared launch arguments {set(args) - declared}'
        opts = {k: v for k, v in args.items() if k not in ('respawn', 'overrides')}
        profiles.build_from_launch(profile, opts, args.get('overrides', ''))  # raises on a bad value
    assert len(domains) == 1, f'services in different ROS domains: {domains}'


def test_compose_train_setup_covers_every_vehicle_once(compose):
    nodes = []
    trainers = []
    for name, svc in compose['services'].items():
        profile, args = launch_of(svc)
        if profile != 'train':
            continue
        assert 'train' in svc.get('profiles', [])
        built = profiles.build_from_launch('train', args)
        nodes += [n for n in built.nodes if n.executable != 'trainer_node']
        trainers += [n for n in built.nodes if n.executable == 'trainer_node']
    assert len(trainers) == 1, 'exactly one trainer over all train services'
    labels = [n.label for n in nodes]
    assert len(labels) == len(set(labels)), 'two services start the same namespace'
    sims = [n for n in nodes if n.executable == 'sim_node']
    ports = [p for s in sims for p in (s.parameters['mavlink_local_port'], s.parameters['mavlink_remote_port'])]
    assert len(ports) == len(set(ports)), 'MAVLink ports overlap (all services share the host network)'
    assert sorted(trainers[0].parameters['namespaces']) == sorted('/' + s.namespace for s in sims)
