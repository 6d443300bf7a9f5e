"""Build script of the ament_python package ``brachiation_sim``."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'brachiation_sim'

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
    description='Simulator node of the brachiation robot: RK4 integration of the nonlinear model, JointState with angles only.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': ['sim_node = brachiation_sim.commands:sim_node',
                            'brachiation-urdf = brachiation_sim.commands:urdf'],
    },
)
