"""Build script of the ament_python package ``brachiation_control``."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'brachiation_control'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='brachiation developers',
    maintainer_email='dev@example.com',
    description='Nonlinear optimal H-infinity controller (Riccati re-solved every tick) and controller node.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': ['controller_node = brachiation_control.commands:controller_node'],
    },
)
