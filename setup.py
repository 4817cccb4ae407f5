"""
Setuptools build of the rcerrt_ros ament_python package.

Installs the ament layout: the package marker into the ament resource index, package.xml,
and every file under config/ and launch/ into share/rcerrt_ros (subfolders kept), and the
node executables ``planner``, ``gripper_sim`` and ``executor``. With colcon, setup.cfg puts
the executables under lib/rcerrt_ros so that ``ros2 run rcerrt_ros planner`` finds them.
"""

from glob import glob
import os

from setuptools import find_packages, setup

PACKAGE_NAME = 'rcerrt_ros'
HERE = os.path.dirname(os.path.abspath(__file__))


def share_tree(folder: str) -> list[tuple[str, list[str]]]:
    """
    Return data_files entries that install every file under ``folder`` into the share dir.

    Args:
        folder: A folder relative to this file, e.g. ``config``.

    Returns:
        (destination, files) pairs, one per folder that holds files, keeping subfolders.
    """
    entries: dict[str, list[str]] = {}
    pattern = os.path.join(folder, '**', '*')
    for path in sorted(glob(pattern, root_dir=HERE, recursive=True)):
        if not os.path.isfile(os.path.join(HERE, path)) or '__pycache__' in path.split(os.sep):
            continue
        destination = os.path.join('share', PACKAGE_NAME, os.path.dirname(path))
        entries.setdefault(destination, []).append(path)
    return sorted(entries.items())


setup(
    name=PACKAGE_NAME,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE_NAME]),
        ('share/' + PACKAGE_NAME, ['package.xml']),
        *share_tree('config'),
        *share_tree('launch'),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='rcerrt_ros maintainers',
    maintainer_email='rcerrt@example.com',
    description='Reactive CERRT planning and contact-reactive execution for ROS 2.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'planner = rcerrt_ros.nodes.planner_node:main',
            'gripper_sim = rcerrt_ros.nodes.gripper_sim_node:main',
            'executor = rcerrt_ros.nodes.executor_node:main',
        ],
    },
)
