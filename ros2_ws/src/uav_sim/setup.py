import os
from glob import glob

from setuptools import find_packages, setup

package_name = 'uav_sim'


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
    description='pybullet corridor/tunnel world, PX4-like vehicle and flight controller, LiDAR, reward, gymnasium env, PX4-SITL-like MAVLink endpoint and sim_node.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'sim_node = uav_sim.sim_node:main',
        ],
    },
)
