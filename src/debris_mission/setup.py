"""Build script of the ament_python package debris_mission."""
from setuptools import find_packages, setup

PACKAGE_NAME = 'debris_mission'

setup(
    name=PACKAGE_NAME,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE_NAME]),
        ('share/' + PACKAGE_NAME, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Debris GNC maintainers',
    maintainer_email='maintainers@debris-gnc.org',
    description='Bring-up: graph launcher, rosbag2-compatible MCAP recorder, metrics and plots.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'mission = debris_mission.launcher:main',
            'recorder = debris_mission.recorder_node:main',
            'analyze = debris_mission.analyze:main',
            'repair = debris_mission.repair:main',
            'replay = debris_mission.replay_node:main',
            'fc_standin = debris_mission.fc_standin:main',
        ],
    },
)
