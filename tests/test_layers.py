"""The layer rule of docs/map.md, read from the code's imports (ast, nothing is imported):

- a node package never imports another node's package; an offline tool inside a node package
  (anything that is neither its node nor its core) may use a sibling's modules that are free of
  ROS (the head tracker's closed-loop bench uses the detector), never a sibling's node or client;
- no pure core imports rclpy, a ROS message package or anything above the pure cores;
- nothing below the tools and clients layer imports a package of that layer.

Every Python package under ros_ws/src and sim/ is classified, so a new one is covered: a package
under sim/ is a pure core, one this file does not name is a tools/clients package (the top layer:
it may import anything, and nothing below may import it).
"""
from __future__ import annotations

import ast
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest
from rosgraph import ROOT

NODE_PACKAGES = {'icub_bridge', 'object_detector', 'head_tracker', 'grounding_net', 'icub_viewer', 'icub_recorder',
                 'icub_real_adapter', 'word_teacher'}
SHARED_ROS = {'icub_ros'}
PURE_PACKAGES = {'perception_geometry', 'grounding_lab'}   # and every package under sim/
# Each node package's pure core (docs/map.md): its rules without ROS.
CORE_MODULES = {
    'icub_bridge': {'simulation', 'commands'},
    'object_detector': {'detector', 'segmentation', 'descriptors', 'shape_model', 'colours'},
    'head_tracker': {'control', 'gaze'},
    'grounding_net': {'runner', 'live', 'verbal_command', 'swap'},
    'icub_real_adapter': {'adapter'},
    'word_teacher': {'request', 'demonstration', 'lesson'},
}
ROS_TOP_LEVEL = {'rclpy', 'rcl', 'rosidl_runtime_py', 'rosidl_parser', 'rosbag2_py', 'launch', 'launch_ros'}


def is_ros(module: str) -> bool:
    top = module.split('.')[0]
    return top in ROS_TOP_LEVEL or top.endswith(('_msgs', '_interfaces'))


@dataclass(frozen=True)
class Package:
    name: str
    path: Path          # the directory holding __init__.py
    layer: str          # pure / shared / node / tools


@dataclass(frozen=True)
class Import:
    source: str         # dotted name of the importing module
    target: str         # dotted name it imports
    line: int


def discover(src: Path, sim: Path) -> dict[str, Package]:
    found = {}
    for init in sorted(list(src.glob('*/*/__init__.py')) + list(sim.glob('*/__init__.py'))):
        name, path = init.parent.name, init.parent
        if path.parent.parent == src and not (path.parent / 'package.xml').exists():
            continue
        if path.parent == sim or name in PURE_PACKAGES:
            layer = 'pure'
        elif name in SHARED_ROS:
            layer = 'shared'
        elif name in NODE_PACKAGES:
            layer = 'node'
        else:
            layer = 'tools'
        found[name] = Package(name, path, layer)
    return found


def module_name(package: Package, source: Path) -> str:
    parts = list(source.relative_to(package.path).with_suffix('').parts)
    if parts[-1] == '__init__':
        parts = parts[:-1]
    return '.'.join([package.name, *parts])


def imports_of(package: Package) -> list[Import]:
    found = []
    for source in sorted(package.path.rglob('*.py')):
        name = module_name(package, source)
        is_init = source.name == '__init__.py'
        for node in ast.walk(ast.parse(source.read_text(), str(source))):
            if isinstance(node, ast.Import):
                found += [Import(name, alias.name, node.lineno) for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = name.split('.')
                    base = base[:len(base) - node.level + (1 if is_init else 0)]
                    prefix = '.'.join(base)
                    if node.module:
                        found.append(Import(name, f'{prefix}.{node.module}', node.lineno))
                    else:  # from . import a, b: each a module (or a name) of the package
                        found += [Import(name, f'{prefix}.{alias.name}', node.lineno) for alias in node.names]
                elif node.module:
                    # from pkg import mod: mod may be a module; the rule looks at pkg.mod when it is one
                    found += [Import(name, f'{node.module}.{alias.name}', node.lineno) for alias in node.names]
    return found


def resolve(target: str, packages: dict[str, Package]) -> str:
    """The module an import names: `a.b.c` (c a name in module a.b) -> a.b, when a/b.py exists."""
    parts = target.split('.')
    package = packages.get(parts[0])
    if package is None:
        return target
    for end in range(len(parts), 0, -1):
        relative = parts[1:end]
        path = package.path.joinpath(*relative)
        if (path.with_suffix('.py').exists() and relative) or (path / '__init__.py').exists():
            return '.'.join(parts[:end])
    return parts[0]


def role(module: str, packages: dict[str, Package]) -> str:
    """pure / shared / node (a node module) / core / nodetool (a tool inside a node package) / tools."""
    parts = module.split('.')
    package = packages[parts[0]]
    if package.layer != 'node':
        return package.layer
    leaf = parts[1] if len(parts) > 1 else ''
    if leaf in CORE_MODULES.get(package.name, ()):
        return 'core'
    if leaf == 'node' or leaf.endswith('_node'):
        return 'node'
    return 'nodetool'


def ros_free(module: str, packages: dict[str, Package], graph: dict[str, set[str]], seen=None) -> bool:
    """Whether a module imports no ROS, directly or through the project's modules."""
    seen = set() if seen is None else seen
    if module in seen:
        return True
    seen.add(module)
    for target in graph.get(module, ()):
        if is_ros(target):
            return False
        if target.split('.')[0] in packages and role(target, packages) in ('shared', 'node', 'tools'):
            return False
        if target.split('.')[0] in packages and not ros_free(target, packages, graph, seen):
            return False
    return True


def violations(packages: dict[str, Package]) -> list[str]:
    all_imports = {p: imports_of(pkg) for p, pkg in packages.items()}
    graph: dict[str, set[str]] = {}
    for found in all_imports.values():
        for imp in found:
            graph.setdefault(imp.source, set()).add(imp.target if is_ros(imp.target) else resolve(imp.target, packages))
    problems = []
    for found in all_imports.values():
        for imp in found:
            source_role = role(imp.source, packages)
            where = f'{imp.source} (line {imp.line}) imports {imp.target}'
            if source_role in ('pure', 'core') and is_ros(imp.target):
                problems.append(f'{where}: a pure core imports ROS')
                continue
            top = imp.target.split('.')[0]
            if top not in packages or top == imp.source.split('.')[0]:
                if top in packages and source_role in ('pure', 'core'):
                    target_role = role(resolve(imp.target, packages), packages)
                    if target_role not in ('pure', 'core'):
                        problems.append(f'{where}: a pure core imports its package\'s {target_role} module')
                continue
            target = resolve(imp.target, packages)
            target_layer = packages[top].layer
            target_role = role(target, packages)
            if target_layer == 'tools' and source_role != 'tools':
                problems.append(f'{where}: an import of the tools/clients layer from below it')
            elif source_role in ('pure', 'core') and target_role not in ('pure', 'core'):
                problems.append(f'{where}: a pure core imports the {target_role} layer')
            elif source_role == 'shared' and target_layer == 'node':
                problems.append(f'{where}: the shared ROS layer imports a node package')
            elif source_role in ('node', 'core') and target_layer == 'node':
                problems.append(f'{where}: a node package imports another node\'s package')
            elif source_role == 'nodetool' and target_layer == 'node' and not ros_free(target, packages, graph):
                problems.append(f'{where}: a tool inside a node package may use a sibling\'s ROS-free '
                                'modules only')
    return problems


SRC, SIM = ROOT / 'ros_ws' / 'src', ROOT / 'sim'
PACKAGES = discover(SRC, SIM)


def test_every_package_of_the_tree_is_classified():
    on_disk = {p.parent.name for p in SRC.glob('*/*/__init__.py') if (p.parent.parent / 'package.xml').exists()}
    on_disk |= {p.parent.name for p in SIM.glob('*/__init__.py')}
    assert set(PACKAGES) == on_disk
    assert {p.name for p in PACKAGES.values() if p.layer == 'pure'} >= PURE_PACKAGES & on_disk | {'icub_sim'}


@pytest.mark.parametrize('package', sorted(CORE_MODULES))
def test_the_named_core_modules_exist(package):
    if package not in PACKAGES:
        pytest.skip(f'{package} is not in this tree')
    missing = [m for m in CORE_MODULES[package] if not (PACKAGES[package].path / f'{m}.py').exists()]
    assert not missing, f'{package} has no {missing}: update CORE_MODULES (and docs/map.md)'


def test_the_tree_keeps_the_layer_rule():
    problems = violations(PACKAGES)
    assert not problems, '\n'.join(problems)



# Ray (the sweep runner's engine) stays out of everything but the runner: the live graph never loads
# it, and grounding_lab imports without it (the runner imports it inside its functions).
RAY_USERS = {'grounding_lab.sweep', 'grounding_lab.sweep_task'}


def test_only_the_sweep_runner_imports_ray():
    users = {imp.source for pkg in PACKAGES.values() for imp in imports_of(pkg) if imp.target.split('.')[0] == 'ray'}
    assert users <= RAY_USERS, f'{sorted(users - RAY_USERS)} import ray: only the sweep runner may'


@pytest.mark.parametrize('module', sorted(RAY_USERS))
def test_the_sweep_runner_imports_ray_lazily(module):
    package, leaf = module.split('.')
    tree = ast.parse((PACKAGES[package].path / f'{leaf}.py').read_text())
    top_level = [n for n in tree.body if isinstance(n, (ast.Import, ast.ImportFrom))]
    names = [a.name for n in top_level if isinstance(n, ast.Import) for a in n.names]
    names += [n.module for n in top_level if isinstance(n, ast.ImportFrom) and n.module]
    assert not [n for n in names if n.split('.')[0] == 'ray'], f'{module} imports ray when it loads'

# --- the checker itself, on small trees it must judge --------------------------------------


def make_tree(tmp_path: Path, files: dict[str, str]) -> dict[str, Package]:
    src, sim = tmp_path / 'src', tmp_path / 'sim'
    for relative, text in files.items():
        path = (sim if relative.startswith('icub_sim/') else src) / (
            relative if relative.startswith('icub_sim/') else f'{relative.split("/")[0]}/{relative}')
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
        if not relative.startswith('icub_sim/'):
            (src / relative.split('/')[0] / 'package.xml').write_text('<package/>')
    for init_dir in {p.parent for p in list(src.rglob('*.py')) + list(sim.rglob('*.py'))}:
        (init_dir / '__init__.py').touch()
    return discover(src, sim)


BASE = {
    'icub_sim/world.py': 'import numpy\n',
    'icub_ros/qos.py': 'from rclpy.qos import QoSProfile\n',
    'object_detector/detector.py': 'from icub_sim import world\n',
    'object_detector/node.py': 'import rclpy\nfrom .detector import x\nfrom icub_ros import qos\n',
    'head_tracker/control.py': 'import math\n',
    'head_tracker/bench.py': 'from object_detector.detector import Detector\n',
    'head_tracker/node.py': 'from rclpy.node import Node\nfrom . import control\n',
    'icub_graph/supervisor.py': 'import rclpy\nfrom head_tracker import node\nfrom object_detector import detector\n',
}


def test_the_checker_passes_a_tree_that_keeps_the_rule(tmp_path):
    packages = make_tree(tmp_path, BASE)
    assert packages['icub_graph'].layer == 'tools' and packages['icub_sim'].layer == 'pure'
    assert violations(packages) == []


@pytest.mark.parametrize('path, text, problem', [
    ('head_tracker/node.py', 'from object_detector.detector import Detector\n', "another node's package"),
    ('head_tracker/node.py', 'import object_detector.node\n', "another node's package"),
    ('head_tracker/control.py', 'from object_detector import detector\n', "another node's package"),
    ('head_tracker/bench.py', 'from object_detector.node import DetectorNode\n', 'ROS-free modules only'),
    ('head_tracker/control.py', 'import rclpy\n', 'imports ROS'),
    ('head_tracker/control.py', 'from std_msgs.msg import String\n', 'imports ROS'),
    ('head_tracker/control.py', 'from .node import TrackerNode\n', "its package's node module"),
    ('head_tracker/control.py', 'from icub_ros import qos\n', 'the shared layer'),
    ('icub_sim/world.py', 'from rclpy.node import Node\n', 'imports ROS'),
    ('icub_sim/world.py', 'from icub_graph import supervisor\n', 'tools/clients layer'),
    ('icub_ros/qos.py', 'from head_tracker import gaze\n', 'shared ROS layer imports a node package'),
    ('object_detector/node.py', 'import icub_graph.supervisor\n', 'tools/clients layer'),
], ids=lambda v: v.strip().replace(' ', '_') if isinstance(v, str) and '\n' in v else None)
def test_the_checker_finds_each_kind_of_breach(tmp_path, path, text, problem):
    files = dict(BASE)
    files[path] = files.get(path, '') + text
    problems = violations(make_tree(tmp_path, files))
    source = path.removesuffix('.py').replace('/', '.')
    # the breach itself; modules that use the breaching one may be named too (a core now ROS-bound)
    assert [p for p in problems if p.startswith(f'{source} ') and problem in p], problems
    assert all(p.startswith(f'{source} ') or 'ROS-free modules only' in p for p in problems), problems


if __name__ == '__main__':  # a listing for a reader: python tests/test_layers.py
    for pkg in PACKAGES.values():
        print(f'{pkg.layer:7} {pkg.name}')
    sys.exit(1 if violations(PACKAGES) else 0)
