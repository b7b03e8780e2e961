from setuptools import find_packages, setup

package_name = 'corhda_tools'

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
    description="CORHDA tools: the corhda CLI (it assembles every package's sub-commands), the demo, the Foxglove snapshot of a running demo, slow_day (a slow machine on demand); the offline evaluation is corhda_eval's.",
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'corhda = corhda_tools.cli:main',
        ],
    },
)
