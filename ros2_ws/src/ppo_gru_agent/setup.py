import os
from glob import glob

from setuptools import find_packages, setup

package_name = 'ppo_gru_agent'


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
    package_data={package_name: ['checkpoints/*', 'checkpoints/**/*']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ]
    + _tree('checkpoints', 'checkpoints')
    + _tree('ppo_gru_agent/checkpoints', 'checkpoints'),
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='deltanav developers',
    maintainer_email='dev@deltanav.org',
    description='Recurrent PPO (GRU/LSTM) actor-critic, train/evaluate/compare/export CLIs, policy_node, trainer_node and the shipped checkpoints.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'train = ppo_gru_agent.train:main',
            'evaluate = ppo_gru_agent.evaluate:main',
            'compare = ppo_gru_agent.compare:main',
            'export_onnx = ppo_gru_agent.export_onnx:main',
            'policy_node = ppo_gru_agent.policy_node:main',
            'trainer_node = ppo_gru_agent.trainer_node:main',
            'demo = ppo_gru_agent.demo:main',
        ],
    },
)
