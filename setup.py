from glob import glob

from setuptools import find_packages, setup

package_name = 'multileg_ros'

# ROS 2 packages are not install_requires: on a ROS install they come from the distribution.
# In a plain virtual environment one extra brings one distribution's PyPI wheels: 'ros' (or
# 'ros-kilted') for Kilted, 'ros-jazzy' for Jazzy.  Both sets need the 'ros-rclpy'
# distribution, so a virtual environment holds one of them.
ROS_PACKAGES = ('rclpy', 'rmw-fastrtps-cpp', 'std-msgs', 'sensor-msgs', 'geometry-msgs',
                'nav-msgs', 'visualization-msgs', 'rosgraph-msgs', 'std-srvs')
# What `multileg interfaces build` compiles tf2_msgs and simulation_interfaces with (no wheel
# provides those two): the generators and the CMake modules they load, per distribution, and
# ament_package and catkin_pkg (one wheel each for all distributions).
INTERFACE_BUILD_PACKAGES = {
    'kilted': ('rosidl-default-generators', 'rosidl-core-generators', 'ament-cmake',
               'ament-cmake-include-directories', 'ament-cmake-ros-core'),
    'jazzy': ('rosidl-default-generators', 'rosidl-core-generators', 'ament-cmake',
              'ament-cmake-include-directories', 'ament-cmake-ros', 'ament-cmake-gmock',
              'ament-cmake-gtest', 'ament-cmake-pytest', 'python-cmake-module'),
}


# The documentation site (docs/); the suite builds it too.
DOCS = ['sphinx', 'numpydoc', 'sphinx-rtd-theme', 'myst-parser', 'sphinx-mathjax-offline']


def ros_wheels(distribution):
    return [f'ros-{distribution}-{package}'
            for package in ROS_PACKAGES + INTERFACE_BUILD_PACKAGES[distribution]
            ] + ['ros-ament-package', 'catkin-pkg']


setup(
    name=package_name,
    version='0.2.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml', 'LICENSE']),
        ('share/' + package_name + '/config',
         glob('config/*.yaml') + glob('config/*.xml') + glob('config/*.rviz')),
        ('share/' + package_name + '/launch', glob('launch/*.launch.xml')),
    ],
    python_requires='>=3.10',
    install_requires=['setuptools', 'numpy', 'scipy', 'numba', 'matplotlib', 'pillow',
                      'pyyaml', 'rosbags>=0.11'],
    extras_require={
        'ros': ros_wheels('kilted'),
        'ros-kilted': ros_wheels('kilted'),
        'ros-jazzy': ros_wheels('jazzy'),
        'dask': ['dask[distributed]'],
        'video': ['imageio-ffmpeg'],
        'docs': DOCS,
        'test': ['pytest', 'pytest-xdist', 'colcon-core', 'colcon-ros', 'colcon-python-setup-py',
                 'ros-ament-package', 'yourdfpy', 'vermin', 'imageio-ffmpeg', *DOCS],
    },
    zip_safe=True,
    maintainer='multileg_ros maintainers',
    maintainer_email='maintainers@multileg-ros.invalid',
    description='Springy multi-link body of multi-legged walkers: simulation, ROS 2 nodes, '
                'bag analysis.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'multileg = multileg_ros.cli.main:main',
            'sim_node = multileg_ros.ros.sim_node:main',
            'gait_node = multileg_ros.ros.gait_node:main',
            'controller_node = multileg_ros.ros.controller_node:main',
            'bag_recorder = multileg_ros.ros.bag_recorder:main',
            'walk = multileg_ros.ros.walk:main',
            'rviz_viewer = multileg_ros.ros.rviz_viewer:main',
        ],
    },
)
