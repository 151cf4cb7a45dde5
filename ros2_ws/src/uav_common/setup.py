from setuptools import find_packages, setup

package_name = 'uav_common'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='deltanav developers',
    maintainer_email='dev@deltanav.org',
    description='What every deltanav node shares: declared parameters with their ranges, and the node main().',
    license='Apache-2.0',
)
