"""Build script of the ament_python package ``brachiation_experiments``."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'brachiation_experiments'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config/scenarios', glob('config/scenarios/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='brachiation developers',
    maintainer_email='dev@example.com',
    description='Closed-loop experiments: scenarios, rosbag recorder, bag analysis, paper tables.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'brachiation-run = brachiation_experiments.commands:run',
            'brachiation-record = brachiation_experiments.commands:record',
            'brachiation-stack = brachiation_experiments.commands:stack',
            'brachiation-analyze = brachiation_experiments.commands:analyze',
            'brachiation-reproduce = brachiation_experiments.commands:reproduce',
            'setpoint_player = brachiation_experiments.commands:setpoint_player',
            'brachiation-animate = brachiation_experiments.commands:animate',
            'brachiation-setpoint = brachiation_experiments.commands:setpoint',
            'brachiation-traverse = brachiation_experiments.commands:traverse',
        ],
    },
)
