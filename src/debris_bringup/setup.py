"""Build script of the ament_python package debris_bringup."""
from glob import glob
import os

from setuptools import find_packages, setup

PACKAGE_NAME = 'debris_bringup'
HERE = os.path.dirname(os.path.abspath(__file__))
# The repository's top-level config/ (it stays at the top: the project's layout).
CONFIG_FILES = sorted(os.path.relpath(f, HERE) for f in
                      glob(os.path.join(HERE, '..', '..', 'config', '*.yaml')))

setup(
    name=PACKAGE_NAME,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE_NAME]),
        ('share/' + PACKAGE_NAME, ['package.xml', 'README.md']),
        # the repository's top-level config/ (parameter and world files), resolved at run time
        # through the ament index: get_package_share_directory('debris_bringup') / 'config'
        ('share/' + PACKAGE_NAME + '/config', CONFIG_FILES),
        ('share/' + PACKAGE_NAME + '/launch', ['launch/mission.launch.py']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Debris GNC maintainers',
    maintainer_email='maintainers@debris-gnc.org',
    description=('Bring-up: the mission launcher (parameters, processes, supervision), the launch '
                 'file and the installed config.'),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'mission = debris_bringup.launcher:main',
            'composed = debris_bringup.composed:main',
        ],
    },
)
