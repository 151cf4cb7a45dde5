"""List the executables that ``./deltanav run`` (and ``ros2 run``) can start.

Stands in for ``ros2 pkg executables``, which is not available as a wheel. It looks each package up
in the ament resource index of every prefix on AMENT_PREFIX_PATH (as ``ros2 run`` does) and prints
``<package> <executable>`` for every executable file in ``<prefix>/lib/<package>/``.

Usage: list_executables [PACKAGE ...] [--all]
  without PACKAGE: this workspace's packages (those that have executables); --all: every package on
  AMENT_PREFIX_PATH, the venv's wheels included.
"""

import argparse
import os
import sys

_INDEX = os.path.join('share', 'ament_index', 'resource_index', 'packages')


def prefixes():
    return [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]


def packages():
    """{package: prefix}, the first prefix on AMENT_PREFIX_PATH wins (as in ament_index)."""
    found = {}
    for prefix in prefixes():
        index = os.path.join(prefix, _INDEX)
        try:
            names = os.listdir(index)
        except OSError:
            continue
        for name in names:
            if not name.startswith('.'):
                found.setdefault(name, prefix)
    return found


def executables(package, prefix):
    libdir = os.path.join(prefix, 'lib', package)
    try:
        names = sorted(os.listdir(libdir))
    except OSError:
        return []
    return [n for n in names if os.path.isfile(os.path.join(libdir, n)) and os.access(os.path.join(libdir, n), os.X_OK)]


def main(argv=None):
    parser = argparse.ArgumentParser(prog='list_executables', description=__doc__.split('\n\n')[0])
    parser.add_argument('packages', nargs='*', help='only these packages')
    parser.add_argument('--all', action='store_true', help='include packages outside this workspace')
    argv = list(sys.argv[1:] if argv is None else argv)
    if '--ros-args' in argv:  # like a node, ignore the ROS arguments (up to a lone '--')
        i = argv.index('--ros-args')
        rest = argv[i + 1 :]
        argv = argv[:i] + (rest[rest.index('--') + 1 :] if '--' in rest else [])
    args = parser.parse_args(argv)

    known = packages()
    if args.packages:
        missing = [p for p in args.packages if p not in known]
        if missing:
            print('package not found: ' + ', '.join(missing), file=sys.stderr)
            return 1
        selected = args.packages
    else:
        # This workspace: colcon's isolated layout puts each package in install/<pkg>.
        selected = sorted(
            p for p, prefix in known.items() if args.all or os.path.basename(os.path.normpath(prefix)) == p
        )
    for package in selected:
        for exe in executables(package, known[package]):
            print(f'{package} {exe}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
