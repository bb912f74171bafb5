from setuptools import find_packages, setup

# The checkout's shared data, installed under share/ so that an install space is
# self-contained (icub_ros.paths finds it through the ament index).
ROOT = '../../../'

package_name = 'object_detector'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/data', [ROOT + 'data/lexicon.json']),
        ('share/' + package_name + '/data/perception', [ROOT + 'data/perception/shape_model.json']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='iCub grounding maintainers',
    maintainer_email='maintainers@users.noreply.example',
    description=("OpenCV object detector: segments the tool and publishes its 4x4 feature matrix "
                 "(the paper's Object Detector)"),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'object_detector = object_detector.node:main',
            'object_detector_calibrate = object_detector.calibrate:main',
        ],
    },
)
