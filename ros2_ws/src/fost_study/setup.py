"""Package definition for fost_study (ament_python)."""

from glob import glob

from setuptools import find_packages, setup

package_name = 'fost_study'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
        ('share/' + package_name + '/data', ['data/paper_tables.csv']),
        ('share/' + package_name + '/config', glob('config/*.json')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='FOST maintainers',
    maintainer_email='maintainers@fost-robotics.dev',
    description='Experiments with the FOST controllers on the simulated arm: offline simulator, '
                'tuner, studies, analysis, recorder, graph container and launch file.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'recorder_node = fost_study.recorder_node:main',
            'graph_container = fost_study.graph_container:main',
            'run_graph = fost_study.run_graph:main',
            'run_study = fost_study.run_study:main',
            'tune = fost_study.tune:console_main',
            'tune_campaign = fost_study.tune_campaign:console_main',
            'tune_live = fost_study.tune_live:main',
            'delay_robustness = fost_study.delay_robustness:main',
            'reproduce = fost_study.reproduce:main',
            'analyze = fost_study.analysis.cli:main',
            'viz_node = fost_study.viz_node:main',
            'driver_host = fost_study.driver_host:main',
        ],
    },
)
