"""Build script of the ament_python package debris_bag."""
from setuptools import find_packages, setup

PACKAGE_NAME = 'debris_bag'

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
    description=('rosbag2-compatible recording and playback: MCAP bag writer, recorder node, '
                 'replay node, repair.'),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'recorder = debris_bag.recorder_node:main',
            'replay = debris_bag.replay_node:main',
            'repair = debris_bag.repair:main',
        ],
    },
)
