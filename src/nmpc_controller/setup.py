"""Build script of the ament_python package nmpc_controller."""
from setuptools import find_packages, setup

PACKAGE_NAME = 'nmpc_controller'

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
    description='NMPC node (CasADi): tracks the leg under thruster saturation and keep-out.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': ['nmpc_node = nmpc_controller.nmpc_node:main',],
    },
)
