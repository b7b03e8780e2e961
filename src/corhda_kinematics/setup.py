import glob

from setuptools import find_packages, setup

package_name = 'corhda_kinematics'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        (f'share/{package_name}/config', sorted(glob.glob('config/*'))),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='CORHDA developers',
    maintainer_email='corhda@example.com',
    description='CORHDA swivel-pulley kinematics, motion laws, pick-and-place planner, robot descriptions (no ROS: the trajectory node is in corhda_trajectory).',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={'console_scripts': []},
)
