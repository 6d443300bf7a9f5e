"""Build script of the ament_python package ``brachiation_planner``."""
from setuptools import find_packages, setup

PACKAGE = 'brachiation_planner'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='brachiation developers',
    maintainer_email='dev@example.com',
    description='Swing planner (direct collocation, quasi-static baseline) and the brachiation state machine of the 3-link robot.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': ['planner_node = brachiation_planner.commands:planner_node',
                            'state_machine_node = brachiation_planner.commands:state_machine_node'],
    },
)
