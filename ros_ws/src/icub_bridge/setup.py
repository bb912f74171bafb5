from setuptools import find_packages, setup

# The checkout's shared data, installed under share/ so that an install space is
# self-contained (icub_ros.paths finds it through the ament index).
ROOT = '../../../'

package_name = 'icub_bridge'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/data', [ROOT + 'data/lexicon.json']),
        ('share/' + package_name + '/data', [ROOT + 'data/dataset_v1.json']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='iCub grounding maintainers',
    maintainer_email='maintainers@users.noreply.example',
    description="Bridge between the PyBullet iCub simulation and ROS 2 topics (the paper's iCub Module)",
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'icub_bridge = icub_bridge.node:main',
            'icub_snapshot = icub_bridge.snapshot:main',
        ],
    },
)
