from setuptools import find_packages, setup

# The checkout's shared data, installed under share/ so that an install space is
# self-contained (icub_ros.paths finds it through the ament index).
ROOT = '../../../'

package_name = 'icub_ros'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config',
         [ROOT + 'config/graph.yaml', ROOT + 'config/fastdds.xml', ROOT + 'config/real_icub.yaml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='iCub grounding maintainers',
    maintainer_email='maintainers@users.noreply.example',
    description="The project's shared ROS 2 layer: QoS, message conversion, paths, node entry and clients",
    license='Apache-2.0',
)
