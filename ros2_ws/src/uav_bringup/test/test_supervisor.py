"""The supervisor behind `./deltanav up`, with real processes (stand-in executables, see conftest.py)."""

import io
import os
import signal
import subprocess
import sys
import time

import pytest

from uav_bringup.profiles import NodeSpec, apply_overrides, build
from uav_bringup.supervisor import ExecutableNotFound, Supervisor, main

pytestmark = pytest.mark.timeout(30)

FAST = dict(sigint_timeout=2.0, sigterm_timeout=1.0, backoff=(0.2, 0.5))


def standin_build(name, standin, **options):
    """A profile whose nodes also get the stand-ins' ``standin_*`` parameters: set after the profile is built, since
    the real nodes do not declare them and ``build`` refuses an undeclared parameter."""
    return apply_overrides(build(name, **options), standin)


def supervisor(standins, profile, tmp_path, **kw):
    kw = dict(FAST, **kw)
    console = kw.pop('console', io.StringIO())
    return Supervisor(
        profile,
        prefixes=[str(standins.prefix)],
        log_dir=str(tmp_path / 'logs'),
        console=console,
        env=standins.env(),
        **kw,
    )


def test_profile_starts_every_node_with_its_ros_args_and_logs(standins, tmp_path):
    prof = build('fly', seed=7, instance=2)
    console = io.StringIO()
    sup = supervisor(standins, prof, tmp_path, console=console)
    sup.start()
    try:
        infos = {d['label']: d for d in standins.wait_for(4)}
        assert set(infos) == {'sim', 'bridge', 'delta', 'policy'}
        for spec in prof.nodes:
            got = infos[spec.label]
            assert got['exe'] == str(standins.prefix / 'lib' / spec.package / spec.executable)
            assert got['namespace'] == '/'
            assert set(got['params']) == set(spec.parameters)
        assert infos['sim']['params']['seed'] == '7'
        assert infos['sim']['params']['mavlink_local_port'] == '14582'
        assert infos['bridge']['params']['fcu_url'] == "'udp://127.0.0.1:14542@127.0.0.1:14582'"
        assert sup.wait(0.3) is None  # still running
    finally:
        t0 = time.monotonic()
        code = sup.stop()
    assert code == 0
    assert time.monotonic() - t0 < 3.0
    assert not standins.wait_dead(standins.all_pids())
    logs = tmp_path / 'logs'
    for label in ('sim', 'bridge', 'delta', 'policy'):
        text = (logs / f'{label}.log').read_text()
        assert f'standin {label} up' in text and f'standin {label} to stderr' in text
        assert f'standin {label} got SIGINT' in text  # a clean SIGINT shutdown, no escalation
    assert (logs / 'supervisor.log').exists() and (logs / 'nodes.json').exists()
    out = console.getvalue()
    assert '[policy] standin policy up' in out and 'SIGTERM' not in out
    # reverse start order: the policy got its SIGINT (and stopped) before the sim
    sup_log = (logs / 'supervisor.log').read_text()
    assert 'all nodes stopped' in sup_log


def test_namespaced_train_profile(standins, tmp_path):
    prof = build('train', sims=2)
    with supervisor(standins, prof, tmp_path) as sup:
        infos = {d['label']: d for d in standins.wait_for(len(prof.nodes))}
        assert sup.running()
    assert set(infos) == {n.label for n in prof.nodes}
    assert infos['uav1/sim']['namespace'] == '/uav1'
    assert ['/clock', '/uav1/clock'] in infos['uav1/policy']['remappings']
    assert ['agent/policy', '/agent/policy'] in infos['uav1/policy']['remappings']
    assert infos['trainer']['params']['namespaces'] == "['/uav0', '/uav1']"
    assert (tmp_path / 'logs' / 'uav1.sim.log').exists()
    assert not standins.wait_dead(standins.all_pids())


def test_kill9_with_restart_on_failure_restarts_and_counts(standins, tmp_path):
    console = io.StringIO()
    sup = supervisor(standins, build('fly'), tmp_path, restart='on-failure', console=console)
    sup.start()
    try:
        first = standins.wait_for(4)
        sim = next(d for d in first if d['label'] == 'sim')
        os.kill(sim['pid'], signal.SIGKILL)
        second = standins.wait_for(2, 'sim')
        assert second[-1]['pid'] != sim['pid']
        assert sup.restarts() == {'sim': 1, 'bridge': 0, 'delta': 0, 'policy': 0}
        assert sup.wait(0.2) is None
    finally:
        code = sup.stop()
    assert code == 0
    out = console.getvalue()
    assert 'node sim (uav_sim sim_node' in out and 'killed by SIGKILL (exit code -9)' in out
    assert str(tmp_path / 'logs' / 'sim.log') in out
    assert 'restarting sim in 0.2 s (restart 1/5)' in out
    log = (tmp_path / 'logs' / 'sim.log').read_text()
    assert log.count('standin sim up') == 2 and 'restart 1:' in log
    assert not standins.wait_dead(standins.all_pids())


def test_failing_node_gives_up_after_max_restarts(standins, tmp_path):
    console = io.StringIO()
    prof = standin_build('mavlink', ['delta.standin_exit_after=0.1', 'delta.standin_exit_code=3'])
    sup = supervisor(
        standins,
        prof,
        tmp_path,
        restart='on-failure',
        max_restarts=2,
        backoff=(0.1, 0.1),
        stop_on_exit=True,
        console=console,
    )
    sup.start()
    code = sup.wait(10)
    assert code == 1
    assert sup.restarts()['delta'] == 2
    out = console.getvalue()
    assert out.count('node delta (lidar_delta delta_node') == 3 and 'exited with code 3' in out
    assert 'giving up on delta' in out and '--stop-on-exit' in sup.reason
    assert not standins.wait_dead(standins.all_pids())


def test_a_dead_node_leaves_the_others_running_and_is_reported(standins, tmp_path):
    console = io.StringIO()
    sup = supervisor(standins, build('fly'), tmp_path, console=console)
    sup.start()
    try:
        infos = {d['label']: d for d in standins.wait_for(4)}
        os.kill(infos['policy']['pid'], signal.SIGKILL)
        deadline = time.monotonic() + 5
        while 'policy' not in sup.down() and time.monotonic() < deadline:
            time.sleep(0.05)
        assert sup.down() == {'policy': -9}
        assert sup.wait(1.0) is None  # the run goes on
        assert all(standins.alive(infos[k]['pid']) for k in ('sim', 'bridge', 'delta'))
        assert standins.infos('policy') == [infos['policy']]  # restart never: not started again
    finally:
        code = sup.stop()
    assert code == 1  # a node had failed
    out = console.getvalue()
    assert 'node policy (ppo_gru_agent policy_node' in out and 'killed by SIGKILL (exit code -9)' in out
    assert (
        'policy is DOWN (was killed by SIGKILL (exit code -9); restart policy never); '
        'still running: sim, bridge, delta' in out
    )
    assert 'down before the stop: policy (was killed by SIGKILL (exit code -9))' in out
    assert not standins.wait_dead(standins.all_pids())


def test_giving_up_leaves_the_node_down_and_the_run_ends_when_every_node_is(standins, tmp_path):
    console = io.StringIO()
    prof = standin_build(
        'mavlink',
        [
            'delta.standin_exit_after=0.1',
            'delta.standin_exit_code=3',
            'bridge.standin_exit_after=2.0',
            'policy.standin_exit_after=2.0',
        ],
    )
    sup = supervisor(
        standins, prof, tmp_path, restart='on-failure', max_restarts=1, backoff=(0.1, 0.1), console=console
    )
    sup.start()
    code = sup.wait(10)
    assert code == 1 and sup.reason == 'every node is down'
    assert sup.down() == {'bridge': 0, 'delta': 3, 'policy': 0}
    out = console.getvalue()
    assert 'giving up on delta' in out and 'delta is DOWN (exited with code 3; kept failing)' in out
    assert not standins.wait_dead(standins.all_pids())


def test_ends_run_node_finishing_ends_the_run_with_0(standins, tmp_path):
    prof = standin_build('replay', ['replay.standin_exit_after=0.5'], bag='some/bag', replay_args='--rate 2')
    sup = supervisor(standins, prof, tmp_path)
    sup.start()
    assert sup.wait(10) == 0
    assert 'replay finished' in sup.reason
    replay = standins.infos('replay')[0]
    assert replay['arguments'][0] == 'some/bag' and replay['arguments'][-2:] == ['--rate', '2']
    assert not standins.wait_dead(standins.all_pids())


def test_stubborn_node_is_escalated_to_sigkill(standins, tmp_path):
    prof = standin_build('mavlink', ['bridge.standin_ignore_sigint=true', 'bridge.standin_ignore_sigterm=true'])
    console = io.StringIO()
    sup = supervisor(standins, prof, tmp_path, sigint_timeout=0.6, sigterm_timeout=0.4, console=console)
    sup.start()
    standins.wait_for(3)
    t0 = time.monotonic()
    assert sup.stop() == 0
    assert time.monotonic() - t0 < 3.0
    out = console.getvalue()
    assert 'SIGTERM to bridge' in out and 'SIGKILL to bridge' in out
    assert next(c for c in sup.children if c.label == 'bridge').proc.returncode == -9
    assert not standins.wait_dead(standins.all_pids())


def test_missing_executable_is_reported_before_anything_starts(standins, tmp_path):
    nodes = [
        NodeSpec('uav_sim', 'sim_node', 'sim'),
        NodeSpec('no_such_pkg', 'x', 'ghost'),
        NodeSpec('uav_sim', 'nope', 'other'),
    ]
    sup = supervisor(standins, nodes, tmp_path)
    with pytest.raises(ExecutableNotFound) as err:
        sup.start()
    msg = str(err.value)
    assert "ghost: package 'no_such_pkg' not found" in msg
    assert "other: no executable 'nope' in package 'uav_sim'" in msg and 'it has: sim_node' in msg
    assert standins.infos() == []


def run_cli(standins, tmp_path, *args):
    env = standins.env(PYTHONPATH=os.pathsep.join(sys.path))
    return subprocess.Popen(
        [sys.executable, '-m', 'uav_bringup.supervisor', 'up', *args, '--log-dir', str(tmp_path / 'logs')],
        env=env,
        cwd=str(tmp_path),
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )


def test_cli_kill9_with_stop_on_exit_stops_all_and_exits_nonzero(standins, tmp_path):
    proc = run_cli(standins, tmp_path, 'fly', '--restart', 'never', '--stop-on-exit')
    try:
        infos = standins.wait_for(4)
        os.kill(next(d for d in infos if d['label'] == 'bridge')['pid'], signal.SIGKILL)
        out, _ = proc.communicate(timeout=8)
    finally:
        proc.kill()
    assert proc.returncode == 1, out
    assert 'node bridge (offboard_bridge bridge_node' in out and 'killed by SIGKILL (exit code -9)' in out
    assert f'log: {tmp_path / "logs" / "bridge.log"}' in out
    assert 'exit status 1' in out
    assert not standins.wait_dead(standins.all_pids())


def test_cli_ctrl_c_stops_all_children_without_orphans(standins, tmp_path):
    proc = run_cli(standins, tmp_path, 'train', '--sims', '2')
    try:
        infos = standins.wait_for(9)
        pids = standins.all_pids()
        assert all(standins.alive(p) for p in pids)
        t0 = time.monotonic()
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=8)
        elapsed = time.monotonic() - t0
    finally:
        proc.kill()
    assert proc.returncode == 0, out
    assert elapsed < 4.0, out
    assert 'stopping (SIGINT received)' in out
    assert '[uav1/sim] standin uav1/sim up' in out and '[trainer] standin trainer got SIGINT' in out
    assert len(infos) == 9 and not standins.wait_dead(pids)


def test_cli_duration_and_dry_run(standins, tmp_path, capsys):
    proc = run_cli(standins, tmp_path, 'mavlink', '--duration', '1', '--quiet')
    out, _ = proc.communicate(timeout=10)
    assert proc.returncode == 0, out
    assert '--duration 1 s elapsed' in out and '[bridge]' not in out
    assert (tmp_path / 'logs' / 'bridge.log').read_text().count('standin bridge up') == 1
    assert not standins.wait_dead(standins.all_pids())

    assert main(['up', 'fly', '--dry-run', '--set', 'sim.world=tunnel']) == 0
    printed = capsys.readouterr().out
    assert 'sim: ' in printed and '-p world:=tunnel' in printed and "__ns:=/" in printed
    assert main(['up', 'fly', '--set', 'nosuchnode.x=1', '--dry-run']) == 2
    assert main(['up', 'nosuchprofile']) == 2
