"""Fixtures for the uav_bringup tests: an ament prefix of tiny stand-in executables (real processes).

Every stand-in is the same stdlib-only script, installed as ``<prefix>/lib/<pkg>/<exe>`` with an ament
index entry, so the supervisor finds it exactly as it finds the real nodes. It parses its own
``--ros-args`` (node name, namespace, ``-p`` parameters, ``-r`` remappings), starts a grandchild
(``sleep``) to check process-group cleanup, writes ``<state>/<label>.<pid>.json`` and then behaves as
its ``standin_*`` parameters say (set with ``--set NODE.standin_exit_after=0.5`` and so on):

* ``standin_exit_after`` (s) / ``standin_exit_code``: exit on its own;
* ``standin_ignore_sigint`` / ``standin_ignore_sigterm``: a stubborn node.
"""

import json
import os
import sys
import time
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1]
TESTS = Path(__file__).resolve().parents[4] / 'tests'  # the helpers shared with the cross-package tests
for path in (SRC, TESTS):
    if str(path) not in sys.path:  # the tests also run from a source tree that was never built
        sys.path.insert(0, str(path))

from reliability_helpers import alive  # noqa: E402

STANDIN = r'''
import json, os, signal, subprocess, sys, time

argv = sys.argv[1:]
cut = argv.index('--ros-args') if '--ros-args' in argv else len(argv)
args, ros = argv[:cut], argv[cut + 1:]
name, ns, params, remaps = os.path.basename(sys.argv[0]), '/', {}, []
i = 0
while i < len(ros):
    flag, value = ros[i], ros[i + 1] if i + 1 < len(ros) else ''
    i += 2
    key, _, val = value.partition(':=')
    if flag == '-r' and key == '__node':
        name = val
    elif flag == '-r' and key == '__ns':
        ns = val
    elif flag == '-r':
        remaps.append([key, val])
    elif flag == '-p':
        params[key] = val
label = (ns.strip('/') + '/' + name).strip('/')
state = os.environ['STANDIN_STATE']
grandchild = subprocess.Popen(['sleep', '300'])
info = dict(pid=os.getpid(), grandchild=grandchild.pid, exe=sys.argv[0], name=name, namespace=ns,
            params=params, remappings=remaps, arguments=args)
tmp = os.path.join(state, '.%s.%d.tmp' % (label.replace('/', '.'), os.getpid()))
with open(tmp, 'w') as f:
    json.dump(info, f)
os.rename(tmp, os.path.join(state, '%s.%d.json' % (label.replace('/', '.'), os.getpid())))


def on_signal(signum, frame):
    print('standin %s got %s' % (label, signal.Signals(signum).name), flush=True)
    grandchild.terminate()
    sys.exit(0)


signal.signal(signal.SIGINT, signal.SIG_IGN if params.get('standin_ignore_sigint') == 'true' else on_signal)
signal.signal(signal.SIGTERM, signal.SIG_IGN if params.get('standin_ignore_sigterm') == 'true' else on_signal)
print('standin %s up, pid %d' % (label, os.getpid()), flush=True)
print('standin %s to stderr' % label, file=sys.stderr, flush=True)
t_exit = float(params.get('standin_exit_after', 'inf'))
t0 = time.monotonic()
while time.monotonic() - t0 < t_exit:
    time.sleep(0.02)
print('standin %s exiting with %s' % (label, params.get('standin_exit_code', '0')), flush=True)
grandchild.terminate()
sys.exit(int(params.get('standin_exit_code', '0')))
'''

EXECUTABLES = {
    'uav_sim': ['sim_node'],
    'offboard_bridge': ['bridge_node'],
    'lidar_delta': ['delta_node'],
    'ppo_gru_agent': ['policy_node', 'trainer_node'],
    'uav_bringup': ['record', 'replay'],
}


class StandIns:
    def __init__(self, root: Path):
        self.prefix = root / 'prefix'
        self.state = root / 'state'
        self.state.mkdir(parents=True)
        index = self.prefix / 'share' / 'ament_index' / 'resource_index' / 'packages'
        index.mkdir(parents=True)
        for pkg, exes in EXECUTABLES.items():
            (index / pkg).write_text('')
            (self.prefix / 'lib' / pkg).mkdir(parents=True)
            for exe in exes:
                path = self.prefix / 'lib' / pkg / exe
                path.write_text(f'#!{sys.executable} -IS\n' + STANDIN)
                path.chmod(0o755)

    def env(self, **extra):
        env = dict(os.environ, STANDIN_STATE=str(self.state), AMENT_PREFIX_PATH=str(self.prefix))
        env.update(extra)
        return env

    def infos(self, label: str | None = None) -> list[dict]:
        """What the stand-ins recorded at start (one per process start), oldest first."""
        pattern = f'{label.replace("/", ".")}.*.json' if label else '*.json'
        files = sorted(self.state.glob(pattern), key=lambda p: p.stat().st_mtime_ns)
        out = []
        for f in files:
            d = json.loads(f.read_text())
            d['label'] = (d['namespace'].strip('/') + '/' + d['name']).strip('/')
            if label is None or d['label'] == label:
                out.append(d)
        return out

    def wait_for(self, count: int, label: str | None = None, timeout: float = 8.0) -> list[dict]:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            got = self.infos(label)
            if len(got) >= count:
                return got
            time.sleep(0.05)
        raise AssertionError(f'{count} start(s) of {label or "any stand-in"} expected, got {len(self.infos(label))}')

    def all_pids(self) -> list[int]:
        return [p for d in self.infos() for p in (d['pid'], d['grandchild'])]


def wait_dead(pids, timeout=3.0) -> list[int]:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        left = [p for p in pids if alive(p)]
        if not left:
            return []
        time.sleep(0.05)
    return [p for p in pids if alive(p)]


@pytest.fixture
def standins(tmp_path, monkeypatch):
    s = StandIns(tmp_path)
    monkeypatch.setenv('STANDIN_STATE', str(s.state))
    yield s
    for pid in s.all_pids():  # never leave anything behind, even when a test failed
        if alive(pid):
            try:
                os.kill(pid, 9)
            except OSError:
                pass


StandIns.alive = staticmethod(alive)
StandIns.wait_dead = staticmethod(wait_dead)
