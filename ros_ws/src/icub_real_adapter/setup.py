from setuptools import find_packages, setup

package_name = 'icub_real_adapter'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='iCub grounding maintainers',
    maintainer_email='maintainers@users.noreply.example',
    description="The graph's robot topics on a real iCub through yarp-devices-ros2 (in place of icub_bridge)",
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'icub_real_adapter = icub_real_adapter.node:main',
        ],
    },
)
