from setuptools import find_packages, setup

package_name = 'corhda_bag'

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
    description='CORHDA bags: rosbag2 v9 record / play / info / reindex on rclpy + rosbags (MCAP, sqlite3), the recorder process and the `corhda bag` verbs.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={'console_scripts': []},
)
