from setuptools import find_packages, setup

package_name = 'word_teacher'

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
    description='Teach the running robot a new word: demonstrate, grow the network, swap it in',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'word_teacher = word_teacher.node:main',
        ],
    },
)
