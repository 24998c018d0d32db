"""Build script of the ament_python package nmpc_controller."""
from setuptools import Extension, find_packages, setup

PACKAGE_NAME = 'nmpc_controller'

setup(
    name=PACKAGE_NAME,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE_NAME]),
        ('share/' + PACKAGE_NAME, ['package.xml', 'README.md']),
    ],
    # the per-period arithmetic of the DAQP real-time iteration, in C (Python's C API only)
    ext_modules=[Extension(PACKAGE_NAME + '._rti_kernel',
                           sources=[PACKAGE_NAME + '/_rti_kernel.c'],
                           extra_compile_args=['-O3', '-std=c99'])],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='Debris GNC maintainers',
    maintainer_email='maintainers@debris-gnc.org',
    description='NMPC node (CasADi): tracks the leg under thruster saturation and keep-out.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': ['nmpc_node = nmpc_controller.nmpc_node:main',],
    },
)
