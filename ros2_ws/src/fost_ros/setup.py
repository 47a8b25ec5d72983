"""Package definition for fost_ros (ament_python)."""

from setuptools import setup

package_name = 'fost_ros'

setup(
    name=package_name,
    version='0.1.0',
    packages=['fost_ros'],
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='FOST maintainers',
    maintainer_email='maintainers@fost-robotics.dev',
    description='rclpy plumbing shared by the FOST nodes: stamps and command tags, CDR codec, '
                'validation, counters, composition, QoS and parameter descriptors, runtime.',
    license='Apache-2.0',
)
