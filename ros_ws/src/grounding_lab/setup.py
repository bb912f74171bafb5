from setuptools import find_packages, setup

package_name = 'grounding_lab'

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
    description="The offline lab: the paper's Jordan P-RNN, its data, training, evaluation and reports",
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'grounding_train = grounding_lab.train:main',
            'grounding_evaluate = grounding_lab.evaluate:main',
        ],
    },
)
