import glob

from setuptools import find_packages, setup

package_name = 'corhda_control'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        (f'share/{package_name}/config', sorted(glob.glob('config/*.yaml'))),

    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='CORHDA developers',
    maintainer_email='corhda@example.com',
    description='CORHDA HC-e hybrid position/force controller without load cells, with IKC, HC-f and HC-tau baselines.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'hybrid_controller = corhda_control.hybrid_controller_node:main',
        ],
    },
)
