"""Package definition for fost_controller (ament_python)."""

from glob import glob

from setuptools import setup

package_name = 'fost_controller'

setup(
    name=package_name,
    version='0.1.0',
    packages=['fost_controller', 'fost_controller.core', 'fost_controller.analysis'],
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
        ('share/' + package_name + '/data', ['data/paper_tables.csv']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='FOST maintainers',
    maintainer_email='maintainers@fost-robotics.dev',
    description='Fractional-order self-tuned fuzzy PID (FOSTFPID) controller node with FOFPID and IOSTFPID comparison controllers, recorder, simulator and cuckoo-search tuner.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'controller_node = fost_controller.controller_node:main',
            'recorder_node = fost_controller.recorder_node:main',
            'graph_container = fost_controller.graph_container:main',
        ],
    },
)
