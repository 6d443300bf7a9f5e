"""Build script of the ament_python package ``brachiation_estimator``."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'brachiation_estimator'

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
    description='H-infinity Kalman filter and estimator node: reconstructs joint rates from joint angles.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': ['estimator_node = brachiation_estimator.commands:estimator_node'],
    },
)
