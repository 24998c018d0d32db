"""Build script of the ament_python package debris_queue."""
from setuptools import find_packages, setup

PACKAGE_NAME = 'debris_queue'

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
    description='Target queue node: loads the debris world and orders the targets (Algorithm 1).',
    license='Apache-2.0',
    entry_points={
        'console_scripts': ['queue_node = debris_queue.queue_node:main',],
    },
)
