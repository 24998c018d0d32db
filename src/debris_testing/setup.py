"""Build script of the ament_python package debris_testing."""
from setuptools import find_packages, setup

PACKAGE_NAME = 'debris_testing'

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
    description=('Test support: the stand-in flight computer, process helpers, polling and shared '
                 'test worlds.'),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'fc_standin = debris_testing.fc_standin:main',
        ],
    },
)
