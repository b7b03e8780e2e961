from setuptools import find_packages, setup

package_name = 'corhda_eval'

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
    description='CORHDA offline evaluation (no DDS): the in-process closed-loop harness, the thesis indices, bag reports and plots, the validation suite, the robustness sweep, commissioning, calibration, the stop suite.',
    license='Apache-2.0',
    tests_require=['pytest'],
)
