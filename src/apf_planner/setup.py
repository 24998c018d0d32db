"""Build script of the ament_python package apf_planner."""
from setuptools import find_packages, setup

PACKAGE_NAME = 'apf_planner'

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
    description='APF planner node: plans each leg between queued targets around spherical debris.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': ['planner_node = apf_planner.planner_node:main',],
    },
)
