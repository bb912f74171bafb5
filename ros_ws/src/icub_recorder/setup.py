from setuptools import find_packages, setup

package_name = 'icub_recorder'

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
    description='Record the graph to MCAP and replay it with the recorded timing',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'icub_record = icub_recorder.recorder_node:main',
            'icub_replay = icub_recorder.replay_node:main',
            'icub_recording = icub_recorder.tool:main',
        ],
    },
)
