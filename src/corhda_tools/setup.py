
from glob import glob

from setuptools import find_packages, setup

package_name = 'corhda_tools'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/urdf', glob('urdf/*.urdf')),
        ('share/' + package_name + '/rviz', glob('rviz/*.rviz')),
        ('share/' + package_name + '/foxglove', glob('foxglove/*.json')),

    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='CORHDA developers',
    maintainer_email='corhda@example.com',
    description='CORHDA tools: corhda CLI, launcher, ros2 fallback, vision stand-in, reports, RViz markers, bag view.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'corhda = corhda_tools.cli:main',
            'pick_pose_publisher = corhda_tools.pick_pose_publisher:main',
            'marker_publisher = corhda_tools.marker_publisher:main',
            'tf_publisher = corhda_tools.tf_publisher:main',
            'foxglove_live = corhda_tools.foxglove_live:main',
        ],
    },
)
