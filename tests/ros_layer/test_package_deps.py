"""Honest package.xml files: every module a package imports is declared, as a ROS dependency
(<depend>/<exec_depend>) or, for what only PyPI has, in its pip-installed comment."""
import ast
import re
import sys
from pathlib import Path

import pytest
from rosgraph import ROOT

SRC = ROOT / 'ros_ws' / 'src'
# import name -> the rosdep key that provides it
ROSDEP = {'numpy': 'python3-numpy', 'cv2': 'python3-opencv', 'torch': 'python3-torch',
          'scipy': 'python3-scipy', 'matplotlib': 'python3-matplotlib', 'tqdm': 'python3-tqdm',
          'yaml': 'python3-yaml', 'aiohttp': 'python3-aiohttp', 'ament_index_python': 'ament_index_python'}
PIP_COMMENT = re.compile(r'<!--\s*pip-installed by scripts/setup\.sh:([^>]*)-->')


def package_dirs():
    return sorted(p.parent for p in SRC.glob('*/package.xml'))


def imported_modules(package: Path) -> set[str]:
    found = set()
    for source in (package / package.name).rglob('*.py'):
        for node in ast.walk(ast.parse(source.read_text())):
            if isinstance(node, ast.Import):
                found |= {alias.name.split('.')[0] for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                found.add(node.module.split('.')[0])
    return found - set(sys.stdlib_module_names) - {package.name, '__future__'}


def declared(package: Path) -> tuple[set[str], set[str]]:
    text = (package / 'package.xml').read_text()
    ros = set(re.findall(r'<(?:exec_)?depend>([^<]+)</(?:exec_)?depend>', text))
    pip = {name.strip() for match in PIP_COMMENT.findall(text) for name in match.split(',') if name.strip()}
    return ros, pip


@pytest.mark.parametrize('package', package_dirs(), ids=lambda p: p.name)
def test_every_import_is_declared(package):
    ros, pip = declared(package)
    workspace = {p.name for p in package_dirs()}
    for module in sorted(imported_modules(package)):
        if module in workspace or module.endswith('_msgs') or module in ('rclpy', 'rcl_interfaces',
                                                                             'builtin_interfaces'):
            assert module in ros, f'{package.name} imports {module} but package.xml does not depend on it'
        elif module in ROSDEP:
            assert ROSDEP[module] in ros, f'{package.name} imports {module}: declare {ROSDEP[module]}'
        else:
            assert module in pip, (f'{package.name} imports {module}, which is neither a declared ROS '
                                   'dependency nor in its "pip-installed by scripts/setup.sh:" comment')
