"""Package manifests: every import is declared under its rosdep key; dependencies run one way.

This is the check that stands in for `rosdep install --from-paths ros2_ws/src` on a full ROS 2
Jazzy machine (not available here): a module imported by a package's installed code must be a
dependency of that package's package.xml (format 3), under the key rosdep resolves.
"""

from __future__ import annotations

import ast
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[2]
PYTHON_PACKAGES = ('fost_ros', 'arm_sim', 'fost_controller', 'fost_study')

#: import name -> rosdep key. ROS packages map to themselves.
ROSDEP_KEYS = {
    'numpy': 'python3-numpy',
    'scipy': 'python3-scipy',
    'yaml': 'python3-yaml',
    'matplotlib': 'python3-matplotlib',
    'psutil': 'python3-psutil',
    'PIL': 'python3-pil',
}
#: pip-only packages (no rosdep key): installed by scripts/setup and docker/Dockerfile from
#: requirements/python.txt; each is imported behind a fallback, only by offline tooling, or
#: only by an optional stand-in (mujoco: arm_sim's mujoco_driver_node and its engine; cma: the
#: tuner's CMA-ES).
PIP_ONLY = {'numba', 'rosbags', 'mcap', 'mcap_ros2', 'distributed', 'dask', 'foxglove',
            'mujoco', 'cma', 'optuna'}
ROS_PACKAGES = {
    'rclpy', 'std_msgs', 'std_srvs', 'sensor_msgs', 'rosgraph_msgs', 'rcl_interfaces',
    'builtin_interfaces', 'fost_msgs', 'fost_ros', 'arm_sim', 'fost_controller', 'fost_study',
    'ament_index_python',
    'diagnostic_msgs', 'launch', 'launch_ros', 'tf2_msgs', 'trajectory_msgs',
}


def manifest(package: str) -> ET.Element:
    """Parse ros2_ws/src/<package>/package.xml."""
    return ET.parse(SRC / package / 'package.xml').getroot()


def declared(package: str) -> set[str]:
    """Every dependency key of a manifest (depend, exec_depend, build_depend, test_depend...)."""
    root = manifest(package)
    tags = ('depend', 'exec_depend', 'build_depend', 'buildtool_depend', 'test_depend',
            'build_export_depend')
    return {e.text.strip() for t in tags for e in root.iter(t) if e.text}


def imported_modules(package: str) -> set[str]:
    """Top-level names imported by the package's Python modules (not its tests)."""
    names: set[str] = set()
    for path in (SRC / package / package).rglob('*.py'):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names.update(a.name.split('.')[0] for a in node.names)
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names.add(node.module.split('.')[0])
    return names


@pytest.mark.parametrize('package', [*PYTHON_PACKAGES, 'fost_msgs'])
def test_manifest_format3(package: str) -> None:
    """Each package.xml is format 3, names its package and a build type."""
    root = manifest(package)
    assert root.get('format') == '3'
    assert root.findtext('name') == package
    assert root.find('export/build_type') is not None
    assert root.find('maintainer').get('email')


@pytest.mark.parametrize('package', PYTHON_PACKAGES)
def test_every_import_is_declared(package: str) -> None:
    """Third-party and ROS imports of the package code appear in package.xml under rosdep keys."""
    stdlib = set(sys.stdlib_module_names) | {'__future__'}
    deps = declared(package)
    missing = []
    for name in sorted(imported_modules(package) - stdlib - PIP_ONLY - {package}):
        key = ROSDEP_KEYS.get(name, name if name in ROS_PACKAGES else None)
        if key is None:
            missing.append(f'{name} (no rosdep key known: add it to ROSDEP_KEYS or PIP_ONLY)')
        elif key not in deps and name not in ('launch', 'launch_ros'):
            missing.append(f'{name} -> <exec_depend>{key}</exec_depend>')
    assert not missing, f'{package}/package.xml lacks: {missing}'


def test_fost_msgs_declares_rosidl() -> None:
    """fost_msgs builds with rosidl and is a member of rosidl_interface_packages."""
    root = manifest('fost_msgs')
    assert 'rosidl_default_generators' in declared('fost_msgs')
    assert 'rosidl_default_runtime' in declared('fost_msgs')
    assert root.findtext('member_of_group') == 'rosidl_interface_packages'
    cmake = (SRC / 'fost_msgs' / 'CMakeLists.txt').read_text()
    for msg in sorted((SRC / 'fost_msgs' / 'msg').glob('*.msg')):
        assert f'msg/{msg.name}' in cmake, f'{msg.name} not in rosidl_generate_interfaces'


#: What each package may depend on among the project's own packages (docs/design.md,
#: "Packages"): the controller stands alone beside the plant, the study sits downstream of both.
ALLOWED_PROJECT_DEPS = {
    'fost_msgs': set(),
    'fost_ros': {'fost_msgs'},
    'arm_sim': {'fost_msgs', 'fost_ros'},
    'fost_controller': {'fost_msgs', 'fost_ros'},
    'fost_study': {'fost_msgs', 'fost_ros', 'arm_sim', 'fost_controller'},
}


@pytest.mark.parametrize('package', sorted(ALLOWED_PROJECT_DEPS))
def test_dependency_direction(package: str) -> None:
    """No package depends on a project package outside its allowed set, in package.xml or code."""
    own = set(ALLOWED_PROJECT_DEPS)
    in_manifest = (declared(package) & own) - {package}
    in_code = ((imported_modules(package) if package != 'fost_msgs' else set()) & own) - {package}
    allowed = ALLOWED_PROJECT_DEPS[package]
    assert in_manifest <= allowed, f'{package}/package.xml depends on {in_manifest - allowed}'
    assert in_code <= allowed, f'{package} code imports {in_code - allowed}'
