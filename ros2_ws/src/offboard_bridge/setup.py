import os
from glob import glob

from setuptools import find_packages, setup

package_name = 'offboard_bridge'


def _tree(src, dst):
    """data_files entries installing every file under src into share/<pkg>/dst (none if src is absent)."""
    entries = {}
    for path in sorted(glob(os.path.join(src, '**', '*'), recursive=True)):
        if os.path.isfile(path) and '__pycache__' not in path:
            rel = os.path.relpath(os.path.dirname(path), src)
            target = os.path.normpath(os.path.join('share', package_name, dst, rel))
            entries.setdefault(target, []).append(path)
    return sorted(entries.items())


setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ]
,
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='deltanav developers',
    maintainer_email='dev@deltanav.org',
    description='MAVROS emulation over MAVLink (pymavlink): bridge_node.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'bridge_node = offboard_bridge.bridge_node:main',
        ],
    },
)
