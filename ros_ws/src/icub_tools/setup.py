from setuptools import find_packages, setup

package_name = 'icub_tools'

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
    description='The demo, the soak and the benchmarks, on top of the graph harness',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'icub_viewer_bench = icub_tools.viewer_bench:main',
        ],
    },
)
