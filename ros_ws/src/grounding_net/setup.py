from setuptools import find_packages, setup

# The checkout's shared data, installed under share/ so that an install space is
# self-contained (icub_ros.paths finds it through the ament index).
ROOT = '../../../'

package_name = 'grounding_net'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/data', [ROOT + 'data/dataset_v1.json']),
        ('share/' + package_name + '/models', [ROOT + 'models/default.pt']),
        ('share/' + package_name + '/models', [ROOT + 'models/default.npz']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='iCub grounding maintainers',
    maintainer_email='maintainers@users.noreply.example',
    description="Jordan P-RNN that grounds basic and abstract action words (the paper's Neural Network Model)",
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'grounding_net = grounding_net.node:main',
        ],
    },
)
