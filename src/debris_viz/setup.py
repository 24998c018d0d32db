"""Build script of the ament_python package debris_viz."""
from setuptools import find_packages, setup

PACKAGE_NAME = 'debris_viz'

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
    description=('Live view of the running graph in Foxglove (3D scene and status values) '
                 'through the Foxglove SDK WebSocket server.'),
    license='Apache-2.0',
    entry_points={
        'console_scripts': ['live_view = debris_viz.live_view:main'],
    },
)
