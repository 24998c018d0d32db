"""Build script of the ament_python package chaser_sim."""
from setuptools import find_packages, setup

PACKAGE_NAME = 'chaser_sim'

setup(
    name=PACKAGE_NAME,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE_NAME]),
        ('share/' + PACKAGE_NAME, ['package.xml', 'README.md']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Debris GNC maintainers',
    maintainer_email='maintainers@debris-gnc.org',
    description='Chaser simulator node: exact linear dynamics or the Basilisk orbital plant, '
                'with saturation; odometry and /clock.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': ['sim_node = chaser_sim.sim_node:main',],
    },
)
