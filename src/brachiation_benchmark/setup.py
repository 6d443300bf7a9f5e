"""Build script of the ament_python package ``brachiation_benchmark``."""
from setuptools import find_packages, setup

PACKAGE = 'brachiation_benchmark'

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
    description='Robustness benchmark: scored controller/filter comparison over perturbed runs '
                '(Dask distributed).',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'brachiation-benchmark = brachiation_benchmark.command:main',
        ],
    },
)
