"""The deltanav entry script: setup is idempotent, `run` behaves like `ros2 run`, the interfaces
import from other processes, and every workspace package is a valid ament package."""

import os
import re
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DELTANAV = ROOT / 'deltanav'
SRC = ROOT / 'ros2_ws' / 'src'
INSTALL = ROOT / 'ros2_ws' / 'install'

AMENT_PYTHON = {
    'uav_sim': ['sim_node'],
    'lidar_delta': ['delta_node'],
    'ppo_gru_agent': ['train', 'evaluate', 'compare', 'export_onnx', 'policy_node', 'trainer_node'],
    'offboard_bridge': ['bridge_node'],
    'uav_bringup': ['record', 'replay', 'supervisor', 'list_executables', 'demo'],
}
INTERFACES = ['uav_interfaces', 'mavros_msgs', 'geographic_msgs']


def deltanav(*args, env=None, timeout=120):
    return subprocess.run(
        [str(DELTANAV), *args],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
        stdin=subprocess.DEVNULL,
    )


def clean_env():
    """The caller's environment without what the deltanav environment sets (as from a fresh shell)."""
    env = dict(os.environ)
    for key in (
        'AMENT_PREFIX_PATH',
        'CMAKE_PREFIX_PATH',
        'COLCON_PREFIX_PATH',
        'PYTHONPATH',
        'LD_LIBRARY_PATH',
        'VIRTUAL_ENV',
        'RMW_IMPLEMENTATION',
        'ROS_AUTOMATIC_DISCOVERY_RANGE',
        'FASTRTPS_DEFAULT_PROFILES_FILE',
        'DELTANAV_ROOT',
        '_ROS_WHEELS_BOOTSTRAP_COMPLETE',
    ):
        env.pop(key, None)
    venv_bin = str(Path(os.environ.get('DELTANAV_VENV', ROOT / '.venv')) / 'bin')
    env['PATH'] = os.pathsep.join(p for p in env.get('PATH', '').split(os.pathsep) if p != venv_bin)
    return env


def test_second_setup_is_a_noop():
    t0 = time.monotonic()
    res = deltanav('setup', timeout=600)
    elapsed = time.monotonic() - t0
    assert res.returncode == 0, res.stderr
    assert 'setup: up to date' in res.stderr, res.stderr
    assert 'colcon build' not in res.stderr and 'pip install' not in res.stderr
    assert elapsed < 5.0, f'no-op setup took {elapsed:.1f} s'
    stamp = (ROOT / '.setup-stamp').read_text()
    assert re.search(r'^pip=[0-9a-f]{64}$', stamp, re.M) and re.search(r'^build=[0-9a-f]{64}$', stamp, re.M)


def test_run_finds_installed_executable_and_passes_args():
    res = deltanav('run', 'uav_bringup', 'list_executables', env=clean_env())
    assert res.returncode == 0, res.stderr
    lines = set(res.stdout.split('\n'))
    for pkg, exes in AMENT_PYTHON.items():
        for exe in exes:
            assert f'{pkg} {exe}' in lines, f'{pkg} {exe} missing from:\n{res.stdout}'
    # positional args and --ros-args ... reach the executable unchanged
    res = deltanav(
        'run', 'uav_bringup', 'list_executables', 'uav_sim', '--ros-args', '-r', '__node:=probe', env=clean_env()
    )
    assert res.returncode == 0, res.stderr
    assert res.stdout.split('\n') == ['uav_sim sim_node', '']


def test_run_is_the_ros2_run_path():
    res = deltanav('env', 'python', '-c', 'import os; print(os.environ["AMENT_PREFIX_PATH"])', env=clean_env())
    assert res.returncode == 0, res.stderr
    prefixes = res.stdout.strip().split(os.pathsep)
    assert str(INSTALL / 'uav_bringup') in prefixes
    assert str(Path(os.environ.get('DELTANAV_VENV', ROOT / '.venv'))) in prefixes
    exe = INSTALL / 'uav_bringup' / 'lib' / 'uav_bringup' / 'list_executables'
    assert exe.is_file() and os.access(exe, os.X_OK)


def test_run_unknown_executable_lists_available():
    res = deltanav('run', 'uav_bringup', 'no_such_exe', env=clean_env())
    assert res.returncode != 0
    assert "no executable 'no_such_exe' in package 'uav_bringup'" in res.stderr
    for exe in AMENT_PYTHON['uav_bringup']:
        assert exe in res.stderr


def test_run_unknown_package():
    res = deltanav('run', 'no_such_pkg', 'x', env=clean_env())
    assert res.returncode != 0
    assert "package 'no_such_pkg' not found" in res.stderr
    assert 'uav_sim' in res.stderr


def test_environment_variables():
    """Fast DDS by default, on loopback only (the shipped profile); a range or a profile of the user's own wins."""
    code = (
        'import os; e = os.environ; print(e["RMW_IMPLEMENTATION"], e["ROS_AUTOMATIC_DISCOVERY_RANGE"], '
        'e.get("FASTRTPS_DEFAULT_PROFILES_FILE", "-"))'
    )
    profile = str(ROOT / 'ros2_ws' / 'src' / 'uav_bringup' / 'config' / 'fastdds_loopback.xml')
    res = deltanav('env', 'python', '-c', code, env=clean_env())
    assert res.returncode == 0, res.stderr
    assert res.stdout.split() == ['rmw_fastrtps_cpp', 'SUBNET', profile]
    assert 'interfaceWhiteList' in Path(profile).read_text()
    env = clean_env()
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'SUBNET'
    res = deltanav('env', 'python', '-c', code, env=env)
    assert res.stdout.split() == ['rmw_fastrtps_cpp', 'SUBNET', '-']
    env = clean_env()
    env['FASTRTPS_DEFAULT_PROFILES_FILE'] = '/etc/my_profile.xml'
    res = deltanav('env', 'python', '-c', code, env=env)
    assert res.stdout.split() == ['rmw_fastrtps_cpp', 'LOCALHOST', '/etc/my_profile.xml']


IMPORT_CODE = '''
from rclpy.serialization import deserialize_message, serialize_message
from uav_interfaces.msg import AgentStep, EpisodeEvent, PolicyWeights, ScanDelta
from uav_interfaces.srv import ResetEpisode, StepSim
from mavros_msgs.msg import State, PositionTarget
from mavros_msgs.srv import CommandBool, SetMode
from ament_index_python.packages import get_package_share_directory
msg = ScanDelta(ranges=[1.0, 2.0], delta=[0.0, 0.5])
assert list(deserialize_message(serialize_message(msg), ScanDelta).delta) == [0.0, 0.5]
for pkg in ("uav_interfaces", "mavros_msgs", "uav_sim", "uav_bringup", "ppo_gru_agent"):
    get_package_share_directory(pkg)
print("ok", State.MODE_PX4_OFFBOARD)
'''


def test_interfaces_import_in_this_environment():
    res = subprocess.run([sys.executable, '-c', IMPORT_CODE], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == 'ok OFFBOARD'


def test_interfaces_import_from_a_fresh_shell():
    res = deltanav('env', 'python', '-c', IMPORT_CODE, env=clean_env())
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == 'ok OFFBOARD'


def test_interfaces_import_with_a_stale_bootstrap_guard():
    """A parent Python process leaves the ROS wheels' re-exec guard set but LD_LIBRARY_PATH gone:
    the deltanav environment still gives a working rclpy."""
    env = clean_env()
    env['_ROS_WHEELS_BOOTSTRAP_COMPLETE'] = '1'
    res = deltanav('env', 'python', '-c', IMPORT_CODE, env=env)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == 'ok OFFBOARD'


def _package_dirs():
    return sorted(p.parent for p in SRC.glob('*/package.xml'))


def test_workspace_has_the_contract_packages():
    names = {p.name for p in _package_dirs()}
    assert set(AMENT_PYTHON) | set(INTERFACES) <= names


@pytest.mark.parametrize('pkg_dir', _package_dirs(), ids=lambda p: p.name)
def test_package_xml_is_valid(pkg_dir):
    root = ET.parse(pkg_dir / 'package.xml').getroot()
    assert root.tag == 'package' and root.get('format') == '3'
    assert root.findtext('name') == pkg_dir.name
    assert re.fullmatch(r'\d+\.\d+\.\d+', root.findtext('version') or '')
    assert (root.findtext('description') or '').strip()
    for maint in root.findall('maintainer'):
        # an invalid e-mail makes colcon silently build the package as plain Python
        assert re.fullmatch(r'[\w.+-]+@[\w-]+(\.[\w-]+)+', maint.get('email') or ''), maint.get('email')
    assert root.findall('maintainer')
    assert [lic.text for lic in root.findall('license')] == ['Apache-2.0']
    assert 'python3-pytest' in [d.text for d in root.findall('test_depend')]
    build_type = root.find('export/build_type').text
    assert build_type in ('ament_cmake', 'ament_python')
    # installed with its ament index entry (what ros2 run and get_package_share_directory need)
    assert (INSTALL / pkg_dir.name / 'share' / 'ament_index' / 'resource_index' / 'packages' / pkg_dir.name).exists()
    if build_type == 'ament_python':
        assert (pkg_dir / 'resource' / pkg_dir.name).is_file()
        assert (pkg_dir / pkg_dir.name / '__init__.py').is_file()
        cfg = (pkg_dir / 'setup.cfg').read_text()
        assert f'script_dir=$base/lib/{pkg_dir.name}' in cfg.replace(' ', '')
        assert f'install_scripts=$base/lib/{pkg_dir.name}' in cfg.replace(' ', '')


COMMANDS = ['setup', 'run', 'test', 'demo', 'up', 'bench', 'env', 'help']


def test_setup_help_is_instant_and_leaves_the_venv_alone(tmp_path):
    env = clean_env()
    env['DELTANAV_VENV'] = str(tmp_path / 'venv')  # would be created by a setup
    stamp = ROOT / '.setup-stamp'
    before = stamp.stat().st_mtime_ns if stamp.exists() else None
    for args in (['setup', '--help'], ['setup', '-h'], ['help', 'setup']):
        t0 = time.monotonic()
        res = deltanav(*args, env=env, timeout=30)
        elapsed = time.monotonic() - t0
        assert res.returncode == 0, res.stderr
        assert res.stdout.startswith('usage: ./deltanav setup'), res.stdout
        assert elapsed < 1.0, f'{args} took {elapsed:.2f} s'
    assert not (tmp_path / 'venv').exists()
    assert (stamp.stat().st_mtime_ns if stamp.exists() else None) == before


@pytest.mark.parametrize('cmd', COMMANDS)
def test_every_command_has_help_without_setup(cmd, tmp_path):
    env = clean_env()
    env['DELTANAV_VENV'] = str(tmp_path / 'venv')  # no environment: setup would have to build one
    for args in ([cmd, '--help'], ['help', cmd]):
        res = deltanav(*args, env=env, timeout=30)
        assert res.returncode == 0, res.stderr
        assert 'usage: ./deltanav' in res.stdout, res.stdout
        assert '[deltanav]' not in res.stderr, res.stderr  # no setup progress
    assert not (tmp_path / 'venv').exists()


@pytest.mark.parametrize('cmd', ['demo', 'up', 'bench'])
def test_wrapped_cli_help_in_a_built_environment(cmd):
    res = deltanav(cmd, '--help', env=clean_env(), timeout=60)
    assert res.returncode == 0, res.stderr
    assert 'usage:' in res.stdout and '--help' in res.stdout, res.stdout
    assert 'setup' not in res.stderr, res.stderr
