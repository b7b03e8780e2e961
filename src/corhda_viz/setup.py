from glob import glob

from setuptools import find_packages, setup

package_name = 'corhda_viz'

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
    description="CORHDA visualisation: TF and RViz markers of the running robot, the frame's and the EE's URDFs, RViz config, the Foxglove live view and its layout, bag_view (a bag's scene as a PNG).",
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'marker_publisher = corhda_viz.marker_publisher:main',
            'tf_publisher = corhda_viz.tf_publisher:main',
            'foxglove_live = corhda_viz.foxglove_live:main',
        ],
    },
)
