"""
Packaging: the colcon route (a ROS workspace) and the venv route (``make install``).

The colcon tests check a build of this repository with the venv's colcon-common-extensions into
a temporary build and install base, as docs/install.md says (the ``colcon_install`` fixture,
``colcon_build.py``). The build takes about a minute (mostly the rosidl code generation of
rcerrt_msgs), so these tests are marked slow; it runs once per session, beside the other tests.
"""

from __future__ import annotations

import configparser
import filecmp
import json
import os
from pathlib import Path
import subprocess
import sys

import pytest

REPO = Path(__file__).resolve().parent.parent
EXECUTABLES = ('planner', 'gripper_sim', 'executor')
PACKAGES = ('rcerrt_ros', 'rcerrt_msgs')
PY = f'python{sys.version_info.major}.{sys.version_info.minor}'


def _share_files(folder: str) -> list[Path]:
    """Files of the repo's ``folder`` that setup.py installs into share/rcerrt_ros."""
    root = REPO / folder
    return sorted(
        path.relative_to(REPO) for path in root.rglob('*')
        if path.is_file() and '__pycache__' not in path.parts
    )


def _run_python(code: str, env: dict[str, str], cwd: Path) -> str:
    result = subprocess.run(
        [sys.executable, '-c', code], env=env, cwd=cwd, capture_output=True, text=True,
        timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
    return result.stdout


@pytest.mark.slow
def test_colcon_installs_the_executables(colcon_install: Path) -> None:
    prefix = colcon_install / 'rcerrt_ros'
    for name in EXECUTABLES:
        path = prefix / 'lib' / 'rcerrt_ros' / name
        assert path.is_file() and os.access(path, os.X_OK), f'{path} missing (ros2 run looks here)'
        assert path.read_text().startswith(f'#!{sys.executable}')
    entry_points = configparser.ConfigParser()
    (found,) = prefix.glob(f'lib/{PY}/site-packages/rcerrt_ros-*-info/entry_points.txt')
    entry_points.read(found)
    assert dict(entry_points['console_scripts']) == {
        name: f'rcerrt_ros.nodes.{name}_node:main' for name in EXECUTABLES}


@pytest.mark.slow
def test_colcon_registers_both_packages(colcon_install: Path) -> None:
    for package in PACKAGES:
        marker = colcon_install / package / 'share' / 'ament_index' / 'resource_index' / 'packages'
        assert (marker / package).is_file()
        assert (colcon_install / package / 'share' / package / 'package.xml').is_file()
    prefixes = os.pathsep.join(str(colcon_install / package) for package in PACKAGES)
    env = dict(os.environ, AMENT_PREFIX_PATH=prefixes)
    code = (
        'import json; from ament_index_python.packages import get_package_share_directory as g;'
        f' print(json.dumps([g(p) for p in {list(PACKAGES)!r}]))'
    )
    shares = json.loads(_run_python(code, env, colcon_install))
    assert shares == [str(colcon_install / package / 'share' / package) for package in PACKAGES]


@pytest.mark.slow
def test_colcon_installs_config_and_launch(colcon_install: Path) -> None:
    share = colcon_install / 'rcerrt_ros' / 'share' / 'rcerrt_ros'
    for relative in _share_files('config') + _share_files('launch'):
        assert (share / relative).is_file(), f'{relative} not installed into {share}'


@pytest.mark.slow
def test_colcon_built_interfaces_work(colcon_install: Path) -> None:
    prefix = colcon_install / 'rcerrt_msgs'
    env = dict(os.environ)
    env['PYTHONPATH'] = str(prefix / 'lib' / PY / 'site-packages')
    env['LD_LIBRARY_PATH'] = os.pathsep.join([str(prefix / 'lib'), env.get('LD_LIBRARY_PATH', '')])
    code = (
        'import rcerrt_msgs, rclpy.serialization as s;'
        ' from rcerrt_msgs.srv import ComputePlan;'
        ' r = ComputePlan.Response(error_code=ComputePlan.Response.TIMEOUT);'
        ' assert s.deserialize_message(s.serialize_message(r), ComputePlan.Response) == r;'
        ' print(rcerrt_msgs.__file__)'
    )
    assert _run_python(code, env, colcon_install).strip().startswith(str(prefix))


def test_venv_install_has_the_executables() -> None:
    for name in EXECUTABLES:
        path = Path(sys.prefix) / 'bin' / name
        assert path.is_file() and os.access(path, os.X_OK), f'{path} missing: run make install'
        assert f'rcerrt_ros.nodes.{name}_node' in path.read_text()


def test_venv_install_is_in_the_ament_index() -> None:
    from ament_index_python.packages import get_package_share_directory

    for package in PACKAGES:
        assert Path(get_package_share_directory(package)) == Path(sys.prefix) / 'share' / package
    share = Path(get_package_share_directory('rcerrt_ros'))
    assert (share / 'package.xml').is_file()
    for relative in _share_files('config') + _share_files('launch'):
        assert (share / relative).is_file(), f'{relative} not installed: run make install'


def test_venv_install_matches_the_sources(tmp_path: Path) -> None:
    """
    Check that the tests run the installed package.

    It must be the current sources (make install).
    """
    env = dict(os.environ)
    env.pop('PYTHONPATH', None)
    installed = Path(_run_python('import rcerrt_ros; print(rcerrt_ros.__file__)', env, tmp_path)
                     .strip()).parent
    assert installed != REPO / 'rcerrt_ros'
    assert installed.is_relative_to(sys.prefix)
    sources = sorted(p.relative_to(REPO / 'rcerrt_ros')
                     for p in (REPO / 'rcerrt_ros').rglob('*.py'))
    copies = sorted(p.relative_to(installed) for p in installed.rglob('*.py'))
    assert copies == sources, 'installed rcerrt_ros differs from the sources: run make install'
    stale = [str(p) for p in sources
             if not filecmp.cmp(REPO / 'rcerrt_ros' / p, installed / p, shallow=False)]
    assert not stale, f'installed copies of {stale} are out of date: run make install'


def test_package_manifests() -> None:
    """Both package.xml files are format 3 with the schema, and the build types are right."""
    import xml.etree.ElementTree as ElementTree

    for path, name, build_type in (
        (REPO / 'package.xml', 'rcerrt_ros', 'ament_python'),
        (REPO / 'msg_schemas' / 'package.xml', 'rcerrt_msgs', 'ament_cmake'),
    ):
        text = path.read_text()
        assert 'package_format3.xsd' in text
        root = ElementTree.fromstring(text)
        assert root.get('format') == '3'
        assert root.findtext('name') == name
        assert root.findtext('export/build_type') == build_type
    msgs = ElementTree.parse(REPO / 'msg_schemas' / 'package.xml').getroot()
    assert msgs.findtext('member_of_group') == 'rosidl_interface_packages'
    exec_depends = {e.text
                    for e in ElementTree.parse(REPO / 'package.xml').getroot().iter('exec_depend')}
    assert {'rclpy', 'rcerrt_msgs', 'python3-numpy'} <= exec_depends
