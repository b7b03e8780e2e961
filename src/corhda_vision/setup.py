from setuptools import find_packages, setup

package_name = 'corhda_vision'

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
    maintainer='CORHDA developers',
    maintainer_email='corhda@example.com',
    description="CORHDA vision stand-in: pick poses (sampled in the bins or read from a file) and pick_pose_publisher, which sends them as the camera would.",
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'pick_pose_publisher = corhda_vision.pick_pose_publisher:main',
        ],
    },
)
