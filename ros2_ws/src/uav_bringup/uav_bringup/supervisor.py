"""Start and supervise a set of nodes: what ``./deltanav up PROFILE`` runs (no ``ros2 launch`` here).

Command line (``python -m uav_bringup.supervisor [up] PROFILE [options]``; ``PROFILE --help`` lists the
profile's own options)::

    ./deltanav up fly --seed 3 --record
    ./deltanav up train --sims 4 --restart on-failure --max-restarts 3
    ./deltanav up mavlink --fcu-url udp://:14540@127.0.0.1:14557
    ./deltanav up replay --bag runs/x/bag --duration 30
    ./deltanav up fly --set sim.lidar_noise_std=0.03 --set policy.policy=gru --dry-run

Each node of the profile (``uav_bringup.profiles``) runs as its own process, found like ``ros2 run`` /
``./deltanav run`` finds it (``<prefix>/lib/<pkg>/<exe>`` of the first AMENT_PREFIX_PATH prefix that has
the package), with ``--ros-args -r __node:=NAME -r __ns:=/NS -p k:=v -r from:=to``. Output goes to one log
file per node (``runs/<name>/logs/<ns>.<node>.log``) and, prefixed with the node's name, to the console.

* Ctrl-C / SIGTERM: SIGINT to the nodes in reverse start order (each gets a moment before the next),
  then SIGTERM, then SIGKILL for whatever is left; a second Ctrl-C skips to SIGKILL. Exit status 0.
* A node that exits: a message names it, its exit status (or signal) and its log (with its last lines).
  ``--restart never`` (default) leaves it down; ``on-failure`` restarts it when its status is not 0,
  ``always`` in any case, with a backoff (0.5 s doubling up to 10 s), at most ``--max-restarts`` times
  per node, then gives up on it. A node left down never takes the others with it: the sim (the
  autopilot) and the bridge keep running, so a dead policy meets PX4's offboard-loss failsafe as on a
  real vehicle, and the report says which nodes are down and why. The run ends when every node is down
  (status 1 if one failed). ``--stop-on-exit``: the first node that is left down stops everything,
  exit 1 (for tests that want to fail fast). A node marked ``ends_run`` in the profile (trainer, replay)
  ends the run when it exits: status 0 when it exited 0, else 1 once no restart is due.
* Exit status of a stopped run (Ctrl-C, ``--duration``): 0, or 1 when a node that failed (non-zero
  status, or a signal) was left down.
* ``--duration SEC``: stop after SEC seconds (status 0 if nothing failed) for scripted runs.

Library use (``./deltanav demo``, tests)::

    from uav_bringup.supervisor import Supervisor
    sup = Supervisor('fly', options={'seed': 3}, log_dir='runs/x/logs')   # or a Profile / [NodeSpec]
    sup.start()
    ...                      # talk to the nodes
    code = sup.stop()        # or sup.wait(timeout) -> exit status, None while running
"""

from __future__ import annotations

import argparse
import collections
import ctypes
import datetime
import json
import os
import shlex
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from typing import IO, Iterable

from uav_common.cli import ArgumentParser, float_range, int_range, output_dir

from .profiles import PROFILES, NodeSpec, Profile, ProfileError, build, profile_def

RESTART_POLICIES = ('never', 'on-failure', 'always')
_INDEX = os.path.join('share', 'ament_index', 'resource_index', 'packages')


class ExecutableNotFound(RuntimeError):
    pass


# ------------------------------------------------------------------------------------------ lookup


def ament_prefixes(env: dict | None = None) -> list[str]:
    env = os.environ if env is None else env
    return [p for p in env.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]


def default_prefixes(env: dict | None = None) -> list[str]:
    """AMENT_PREFIX_PATH, then (for an unsourced shell) the workspace's ``install/<pkg>`` prefixes."""
    prefixes = ament_prefixes(env)
    root = (env or os.environ).get('DELTANAV_ROOT') or os.getcwd()
    install = os.path.join(root, 'ros2_ws', 'install')
    if os.path.isdir(install):
        prefixes += [
            os.path.join(install, d)
            for d in sorted(os.listdir(install))
            if os.path.isdir(os.path.join(install, d, _INDEX))
        ]
    return prefixes


def find_executable(package: str, executable: str, prefixes: Iterable[str]) -> str:
    """``<prefix>/lib/<package>/<executable>`` of the first prefix whose ament index has the package."""
    prefixes = list(prefixes)
    for prefix in prefixes:
        if os.path.exists(os.path.join(prefix, _INDEX, package)):
            path = os.path.join(prefix, 'lib', package, executable)
            if os.path.isfile(path) and os.access(path, os.X_OK):
                return path
            have = sorted(
                f
                for f in _listdir(os.path.join(prefix, 'lib', package))
                if os.access(os.path.join(prefix, 'lib', package, f), os.X_OK)
            )
            raise ExecutableNotFound(
                f"no executable '{executable}' in package '{package}' (looked for {path}; "
                f"it has: {', '.join(have) or 'none'})"
            )
    raise ExecutableNotFound(
        f"package '{package}' not found (no ament index entry in {len(prefixes)} prefix(es) "
        f"of AMENT_PREFIX_PATH; run ./deltanav setup, or source install/setup.bash)"
    )


def _listdir(path):
    try:
        return os.listdir(path)
    except OSError:
        return []


# ----------------------------------------------------------------------------------------- helpers


def describe_status(code: int) -> str:
    if code < 0:
        try:
            return f'was killed by {signal.Signals(-code).name} (exit code {code})'
        except ValueError:
            return f'was killed by signal {-code} (exit code {code})'
    return f'exited with code {code}'


def _set_pdeathsig():  # runs in the child between fork and exec
    try:
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except Exception:
        pass


def _killpg(pgid: int, sig: int) -> bool:
    try:
        os.killpg(pgid, sig)
        return True
    except (ProcessLookupError, PermissionError):
        return False


def default_run_name(profile_name: str) -> str:
    return f'{profile_name}-{datetime.datetime.now().strftime("%Y%m%d-%H%M%S")}'


@dataclass
class Child:
    """One supervised node (across its restarts)."""

    spec: NodeSpec
    command: list[str]
    log_path: str
    proc: subprocess.Popen | None = None
    restarts: int = 0
    exit_codes: list[int] = field(default_factory=list)
    started_at: float = 0.0
    restart_at: float | None = None
    reader: threading.Thread | None = None
    tail: collections.deque = field(default_factory=lambda: collections.deque(maxlen=8))
    down: bool = False
    """Exited and left so (no restart due): the supervisor runs on without it."""

    @property
    def label(self) -> str:
        return self.spec.label

    @property
    def pid(self) -> int | None:
        return self.proc.pid if self.proc else None

    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None


# -------------------------------------------------------------------------------------- supervisor


class Supervisor:
    """Starts the nodes of a profile as supervised processes (see the module docstring).

    :param profile: a profile name (built with ``options`` / ``overrides``), a built
        :class:`~uav_bringup.profiles.Profile`, or a list of :class:`~uav_bringup.profiles.NodeSpec`.
    :param restart: ``never`` | ``on-failure`` | ``always``.
    :param stop_on_exit: stop every node as soon as one is left down (default: the others keep running).
    :param log_dir: one ``<ns>.<node>.log`` per node plus ``supervisor.log`` and ``nodes.json``
        (default ``runs/<profile>-<time>/logs``).
    :param echo: copy supervisor messages to ``console``; ``echo_nodes`` (default: ``echo``): also the
        nodes' output, each line prefixed ``[node]``.
    :param prefixes: where to look executables up (default: AMENT_PREFIX_PATH, then ros2_ws/install).

    Every node gets SIGTERM if the thread that started it dies (PR_SET_PDEATHSIG, so a killed supervisor
    leaves no orphans): call :meth:`start` from a thread that outlives the run (normally the main one).
    """

    def __init__(
        self,
        profile: str | Profile | list[NodeSpec],
        *,
        options: dict | None = None,
        overrides: list[str] | None = None,
        restart: str = 'never',
        max_restarts: int = 5,
        stop_on_exit: bool = False,
        log_dir: str | None = None,
        echo: bool = True,
        echo_nodes: bool | None = None,
        console: IO[str] | None = None,
        prefixes: Iterable[str] | None = None,
        env: dict | None = None,
        cwd: str | None = None,
        backoff: tuple[float, float] = (0.5, 10.0),
        sigint_timeout: float = 5.0,
        sigterm_timeout: float = 3.0,
        poll_interval: float = 0.05,
    ):
        if isinstance(profile, str):
            profile = build(profile, options, overrides)
        elif isinstance(profile, list):
            profile = Profile('custom', {}, list(profile))
        elif options or overrides:
            raise ValueError('options/overrides only with a profile name')
        if restart not in RESTART_POLICIES:
            raise ValueError(f'restart must be one of {RESTART_POLICIES}, not {restart!r}')
        self.profile = profile
        self.restart = restart
        self.max_restarts = int(max_restarts)
        self.stop_on_exit = bool(stop_on_exit)
        self.log_dir = os.path.abspath(log_dir or os.path.join('runs', default_run_name(profile.name), 'logs'))
        self.echo = echo
        self.echo_nodes = echo if echo_nodes is None else echo_nodes
        self.console = console if console is not None else sys.stderr
        self.env = dict(os.environ if env is None else env)
        self.env.setdefault('PYTHONUNBUFFERED', '1')  # line-by-line logs from Python nodes
        self.env.setdefault('RCUTILS_COLORIZED_OUTPUT', '0')
        self.prefixes = list(prefixes) if prefixes is not None else default_prefixes(self.env)
        self.cwd = cwd
        self.backoff = backoff
        self.sigint_timeout = sigint_timeout
        self.sigterm_timeout = sigterm_timeout
        self.poll_interval = poll_interval

        self.children: list[Child] = []
        self.exit_code: int | None = None
        self.reason: str | None = None
        self._lock = threading.RLock()
        self._out_lock = threading.Lock()
        self._stopping = threading.Event()
        self._done = threading.Event()
        self._escalate = threading.Event()
        self._monitor: threading.Thread | None = None
        self._sup_log: IO[str] | None = None
        self._started = False

    # ---------------------------------------------------------------------------------- messages

    def say(self, msg: str):
        line = f'[up] {msg}'
        with self._out_lock:
            if self._sup_log:
                self._sup_log.write(f'{time.strftime("%H:%M:%S")} {line}\n')
                self._sup_log.flush()
            if self.echo:
                self._write_console(line)

    def _write_console(self, line: str):
        try:
            self.console.write(line + '\n')
            self.console.flush()
        except (OSError, ValueError):  # console gone (closed pipe): keep the log files going
            self.echo = self.echo_nodes = False

    # ------------------------------------------------------------------------------------ start

    def resolve(self, strict: bool = True) -> list[Child]:
        """The command line and log file of every node (``strict``: raise ExecutableNotFound listing all
        the executables not found)."""
        children, missing = [], []
        for spec in self.profile.nodes:
            try:
                exe = find_executable(spec.package, spec.executable, self.prefixes)
            except ExecutableNotFound as exc:
                missing.append(f'  {spec.label}: {exc}')
                exe = os.path.join('<missing>', spec.package, spec.executable)
            log = os.path.join(self.log_dir, spec.label.replace('/', '.') + '.log')
            children.append(Child(spec, [exe] + spec.arguments + spec.ros_args(), log))
        if missing and strict:
            raise ExecutableNotFound('cannot start profile {}:\n{}'.format(self.profile.name, '\n'.join(missing)))
        return children

    def start(self) -> 'Supervisor':
        if self._started:
            raise RuntimeError('already started')
        self.children = self.resolve()
        self._started = True
        os.makedirs(self.log_dir, exist_ok=True)
        self._sup_log = open(os.path.join(self.log_dir, 'supervisor.log'), 'a', encoding='utf-8')
        with open(os.path.join(self.log_dir, 'nodes.json'), 'w', encoding='utf-8') as f:
            json.dump(
                dict(
                    self.profile.to_dict(),
                    commands={c.label: c.command for c in self.children},
                    restart=self.restart,
                    max_restarts=self.max_restarts,
                    stop_on_exit=self.stop_on_exit,
                ),
                f,
                indent=2,
            )
        self.say(
            f'profile {self.profile.name}: {len(self.children)} node(s), restart={self.restart}'
            f'{", stop on exit" if self.stop_on_exit else ""}, logs in {self.log_dir}'
        )
        with self._lock:
            for child in self.children:
                self._spawn(child)
        self._monitor = threading.Thread(target=self._run_monitor, name='supervisor-monitor', daemon=True)
        self._monitor.start()
        return self

    def _spawn(self, child: Child):
        os.makedirs(os.path.dirname(child.log_path), exist_ok=True)
        log = open(child.log_path, 'ab', buffering=0)
        stamp = time.strftime('%Y-%m-%d %H:%M:%S')
        what = 'restart %d' % child.restarts if child.restarts else 'start'
        log.write(f'----- {stamp} {what}: {shlex.join(child.command)}\n'.encode())
        try:
            child.proc = subprocess.Popen(
                child.command,
                stdin=subprocess.DEVNULL,
                stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT,
                env=self.env,
                cwd=self.cwd,
                start_new_session=True,
                preexec_fn=_set_pdeathsig,
            )
        except OSError as exc:
            log.write(f'cannot start: {exc}\n'.encode())
            log.close()
            raise
        child.started_at = time.monotonic()
        child.restart_at = None
        child.reader = threading.Thread(
            target=self._pump, args=(child, child.proc, log), daemon=True, name=f'log-{child.label}'
        )
        child.reader.start()
        self.say(f'started {child.label} ({child.spec.package} {child.spec.executable}) pid {child.proc.pid}')

    def _pump(self, child: Child, proc: subprocess.Popen, log):
        prefix = f'[{child.label}] '
        try:
            for raw in iter(proc.stdout.readline, b''):
                log.write(raw)
                text = raw.decode('utf-8', 'replace').rstrip('\n')
                child.tail.append(text)
                if self.echo_nodes:
                    with self._out_lock:
                        self._write_console(prefix + text)
        except (OSError, ValueError):
            pass
        finally:
            proc.stdout.close()
            log.close()

    # ---------------------------------------------------------------------------------- monitor

    def _run_monitor(self):
        while not self._stopping.is_set():
            fatal = None
            with self._lock:
                now = time.monotonic()
                for child in self.children:
                    if self._stopping.is_set():
                        break
                    if child.restart_at is not None:
                        if now >= child.restart_at:
                            try:
                                self._spawn(child)
                            except OSError as exc:
                                fatal = (1, f'cannot restart {child.label}: {exc}')
                        continue
                    if child.proc is None or child.proc.returncode is not None:
                        continue
                    code = child.proc.poll()
                    if code is None:
                        continue
                    fatal = self._on_exit(child, code)
                    if fatal:
                        break
                if not fatal and self.children and all(c.down for c in self.children):
                    failed = any(c.exit_codes[-1] != 0 for c in self.children)
                    fatal = (1 if failed else 0, 'every node is down')
            if fatal:
                self._shutdown(*fatal)
                return
            time.sleep(self.poll_interval)
        # Nodes restarted from this thread die with it (PR_SET_PDEATHSIG is per thread): outlive them.
        self._done.wait()

    def _on_exit(self, child: Child, code: int):
        """A node exited on its own: report it, then restart it or say how the run ends."""
        if child.reader:
            child.reader.join(timeout=1.0)
        child.exit_codes.append(code)
        up = time.monotonic() - child.started_at
        self.say(
            f'node {child.label} ({child.spec.package} {child.spec.executable}, pid {child.proc.pid}) '
            f'{describe_status(code)} after {up:.1f} s; log: {child.log_path}'
        )
        for line in list(child.tail)[-5:]:
            self.say(f'    {child.label}| {line}')
        if child.spec.ends_run and code == 0:
            return 0, f'{child.label} finished'
        wants = self.restart == 'always' or (self.restart == 'on-failure' and code != 0)
        if not wants:
            return self._leave_down(child, code, f'restart policy {self.restart}')
        if child.restarts >= self.max_restarts:
            self.say(
                f'giving up on {child.label}: restarted {child.restarts} time(s) already '
                f'(--max-restarts {self.max_restarts})'
            )
            return self._leave_down(child, code, 'kept failing')
        _killpg(child.proc.pid, signal.SIGKILL)  # stragglers of the dead process group
        child.restarts += 1
        delay = min(self.backoff[0] * 2 ** (child.restarts - 1), self.backoff[1])
        if up > 60.0:  # it had been running fine for a while: no long backoff
            delay = self.backoff[0]
        child.restart_at = time.monotonic() + delay
        self.say(f'restarting {child.label} in {delay:.1f} s (restart {child.restarts}/{self.max_restarts})')
        return None

    def _leave_down(self, child: Child, code: int, why: str):
        """No restart for this node: stop everything (``stop_on_exit``, or the node whose job was the
        run's failed), or run on without it."""
        _killpg(child.proc.pid, signal.SIGKILL)  # stragglers of the dead process group
        child.down = True
        if self.stop_on_exit or child.spec.ends_run:
            flag = '--stop-on-exit' if self.stop_on_exit else 'the run ends with it'
            return 1, f'{child.label} {describe_status(code)} ({why}; {flag})'
        running = [c.label for c in self.children if not c.down]
        self.say(
            f'{child.label} is DOWN ({describe_status(code)}; {why}); '
            + (f'still running: {", ".join(running)}' if running else 'no node is left running')
        )
        return None

    def down(self) -> dict[str, int]:
        """The nodes left down so far and their last exit status (negative: killed by that signal)."""
        with self._lock:
            return {c.label: c.exit_codes[-1] for c in self.children if c.down}

    # ------------------------------------------------------------------------------------- stop

    def wait(self, timeout: float | None = None) -> int | None:
        """The exit status once the run has ended (None if still running after ``timeout``)."""
        if not self._started:
            raise RuntimeError('not started')
        self._done.wait(timeout)
        return self.exit_code if self._done.is_set() else None

    def stop(self, reason: str = 'stop requested') -> int:
        """Stop every node (SIGINT in reverse start order, then SIGTERM, then SIGKILL); the exit status
        (0 unless a node had failed before: one left down after a failure, or the run had ended with 1)."""
        if not self._started:
            return 0
        self._shutdown(1 if any(code != 0 for code in self.down().values()) else 0, reason)
        return self.exit_code

    def escalate(self):
        """Skip the remaining grace periods of a running stop (a second Ctrl-C)."""
        self._escalate.set()

    def running(self) -> bool:
        return self._started and not self._done.is_set()

    def restarts(self) -> dict[str, int]:
        return {c.label: c.restarts for c in self.children}

    def _shutdown(self, code: int, reason: str):
        with self._lock:
            if self._stopping.is_set():
                first = False
            else:
                self._stopping.set()
                first = True
                self.exit_code, self.reason = code, reason
        if not first:
            self._done.wait()
            return
        try:
            self.say(f'stopping ({reason})')
            self._terminate_all()
        finally:
            codes = ', '.join(f'{c.label}={c.proc.returncode}' for c in self.children if c.proc)
            down = [f'{c.label} ({describe_status(c.exit_codes[-1])})' for c in self.children if c.down]
            if down:
                self.say(f'down before the stop: {", ".join(down)}')
            self.say(f'all nodes stopped ({codes}); exit status {self.exit_code}')
            with self._out_lock:
                if self._sup_log:
                    self._sup_log.close()
                    self._sup_log = None
            self._done.set()

    def _wait_exit(self, child: Child, deadline: float) -> bool:
        while child.proc.poll() is None:
            if time.monotonic() >= deadline or self._escalate.is_set():
                return False
            time.sleep(0.02)
        return True

    def _terminate_all(self):
        with self._lock:
            for c in self.children:
                c.restart_at = None
            order = [c for c in reversed(self.children) if c.proc is not None]
        live = [c for c in order if c.proc.poll() is None]
        # 1. SIGINT (what Ctrl-C gives a `ros2 run` node), in reverse start order
        end = time.monotonic() + self.sigint_timeout
        for c in live:
            _killpg(c.proc.pid, signal.SIGINT)
            self._wait_exit(c, min(end, time.monotonic() + max(0.5, self.sigint_timeout / max(len(live), 1))))
        for c in live:
            self._wait_exit(c, end)
        # 2. SIGTERM, 3. SIGKILL
        for sig, timeout in ((signal.SIGTERM, self.sigterm_timeout), (signal.SIGKILL, 5.0)):
            left = [c for c in live if c.proc.poll() is None]
            if not left:
                break
            self.say(f'{signal.Signals(sig).name} to {", ".join(c.label for c in left)}')
            end = time.monotonic() + timeout
            for c in left:
                _killpg(c.proc.pid, sig)
            for c in left:
                if sig == signal.SIGKILL:
                    self._escalate.clear()
                self._wait_exit(c, end)
        for c in order:  # whatever the nodes left behind in their process groups
            _killpg(c.proc.pid, signal.SIGKILL)
            if c.reader:
                c.reader.join(timeout=1.0)

    # ---------------------------------------------------------------------------- context manager

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop('leaving the with block')
        return False


# --------------------------------------------------------------------------------------------- CLI


def _general_help() -> str:
    lines = [
        'usage: ./deltanav up PROFILE [profile options] [--restart {never,on-failure,always}]',
        '           [--max-restarts N] [--stop-on-exit] [--log-dir DIR] [--duration SEC]',
        '           [--set NODE.param=VALUE ...]',
        '           [--dry-run]',
        '',
        'profiles (./deltanav up PROFILE --help for their options):',
    ]
    lines += [f'  {p.name:8s} {p.help}' for p in PROFILES.values()]
    return '\n'.join(lines)


def make_parser(profile_name: str) -> argparse.ArgumentParser:
    pdef = profile_def(profile_name)
    ap = ArgumentParser(
        prog=f'./deltanav up {profile_name}',
        description=pdef.help,
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    po = ap.add_argument_group(f'options of profile {profile_name} (ros2 launch: name:=value)')
    for opt in pdef.options:
        kw = dict(dest=opt.name, default=opt.default, help=opt.help)
        if opt.type is bool:
            po.add_argument(opt.flag, action=argparse.BooleanOptionalAction, **kw)
        else:
            po.add_argument(opt.flag, type=opt.type, choices=opt.choices, **kw)
    so = ap.add_argument_group('supervisor')
    so.add_argument('--restart', choices=RESTART_POLICIES, default='never', help='what to do when a node exits')
    so.add_argument('--max-restarts', type=int_range(0), default=5, help='restarts per node before giving up')
    so.add_argument(
        '--stop-on-exit',
        action='store_true',
        help='stop every node when one is left down (default: the others, the sim included, keep running)',
    )
    so.add_argument(
        '--log-dir', default=None, type=output_dir, help='per-node logs (default runs/<profile>-<time>/logs)'
    )
    so.add_argument('--duration', type=float_range(0.0, lo_open=True), default=None, help='stop after SEC seconds')
    so.add_argument(
        '--set',
        action='append',
        default=[],
        metavar='NODE.param=VALUE',
        dest='overrides',
        help='set a node parameter (NODE: sim, or uav0/sim; repeatable)',
    )
    so.add_argument('--dry-run', action='store_true', help='print the command lines and exit')
    so.add_argument('--quiet', action='store_true', help='no node output on the console (logs only)')
    return ap


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] == 'up':
        argv = argv[1:]
    if not argv or argv[0] in ('-h', '--help', 'help', '--list', 'list'):
        print(_general_help())
        return 0 if argv else 2
    name, rest = argv[0], argv[1:]
    if name not in PROFILES:
        print(f'[up] error: unknown profile {name!r}\n\n{_general_help()}', file=sys.stderr)
        return 2
    args = make_parser(name).parse_args(rest)
    options = {o.name: getattr(args, o.name) for o in profile_def(name).options}
    log_dir = args.log_dir or os.path.join('runs', default_run_name(name), 'logs')
    if options.get('record') and not options.get('record_output'):
        options['record_output'] = os.path.join(os.path.dirname(os.path.abspath(log_dir)), 'bag')
    try:
        profile = build(name, options, args.overrides)
        sup = Supervisor(
            profile,
            restart=args.restart,
            max_restarts=args.max_restarts,
            stop_on_exit=args.stop_on_exit,
            log_dir=log_dir,
            echo=True,
            echo_nodes=not args.quiet,
        )
        if args.dry_run:
            for child in sup.resolve(strict=False):
                print(f'{child.label}: {shlex.join(child.command)}')
            return 0
    except (ProfileError, ValueError) as exc:
        print(f'[up] error: {exc}', file=sys.stderr)
        return 2

    got = {'signal': None, 'count': 0}

    def on_signal(signum, _frame):
        got['signal'] = signum
        got['count'] += 1
        if got['count'] > 1:
            sup.escalate()

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        try:
            sup.start()
        except ExecutableNotFound as exc:
            print(f'[up] error: {exc}', file=sys.stderr)
            return 1
        deadline = time.monotonic() + args.duration if args.duration else None
        while True:
            code = sup.wait(0.1)
            if code is not None:
                return code
            if got['signal'] is not None:
                return sup.stop(f'{signal.Signals(got["signal"]).name} received')
            if deadline is not None and time.monotonic() >= deadline:
                return sup.stop(f'--duration {args.duration:g} s elapsed')
    finally:
        for s, h in old.items():
            signal.signal(s, h)


if __name__ == '__main__':
    sys.exit(main())
