from glob import glob

from setuptools import find_packages, setup

package_name = 'corhda_bringup'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/launch', sorted(glob('launch/*.launch.py'))),
        ('share/' + package_name + '/config', sorted(glob('config/*.yaml'))),
        ('share/' + package_name + '/scenarios', sorted(glob('scenarios/*.yaml'))),
        ('share/' + package_name + '/scenarios/validation', sorted(glob('scenarios/validation/*.yaml'))),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='CORHDA developers',
    maintainer_email='corhda@example.com',
    description='CORHDA bringup: launch files (demo, sim, hardware), per-node params files, scenarios.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={'console_scripts': []},
)
