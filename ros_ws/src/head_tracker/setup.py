from setuptools import find_packages, setup

package_name = 'head_tracker'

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
    description="Head tracker: turns the neck to centre the detected tool (the paper's Head Tracker)",
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'head_tracker = head_tracker.node:main',
        ],
    },
)
