from glob import glob

from setuptools import find_packages, setup

package_name = 'icub_viewer'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    # The page (HTML, JS, CSS) ships inside the Python package: the node serves it from there,
    # so nothing is loaded from the internet at run time.
    package_data={package_name: ['static/*']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/static', glob('icub_viewer/static/*')),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='iCub grounding maintainers',
    maintainer_email='maintainers@users.noreply.example',
    description='A live viewer page in the browser: camera, segmentation, joints, status, commands',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'icub_viewer = icub_viewer.node:main',
        ],
    },
)
