import glob

from setuptools import find_packages, setup

package_name = 'corhda_bridge'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        (f'share/{package_name}/config', sorted(glob.glob('config/*'))),
        (f'share/{package_name}/scenarios', sorted(glob.glob('scenarios/*.yaml'))),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='CORHDA developers',
    maintainer_email='corhda@example.com',
    description='CORHDA servo bridge: CiA 402 drives behind a TwinCAT PLC over ADS (pyads), the drive side of the contract in place of hw_sim; a PLC emulator on pyads\' ADS test server for tests.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'ads_bridge = corhda_bridge.ads_bridge_node:main',
            'plc_emulator = corhda_bridge.plc_emulator:main',
        ],
    },
)
