"""The graph as a whole: its nodes and its one parameters file (config/graph.yaml).

run_graph.sh, the benchmarks and the system tests start the same nodes with the same file,
so a system rule (the arm's move time against the network's step) is written once.
    python -m icub_ros.graph nodes         the node executables, one per line
    python -m icub_ros.graph params-file   the path of config/graph.yaml
"""
from __future__ import annotations

import sys
from pathlib import Path

from . import paths

# The paper's Fig. 1 modules, in start order: the robot first, the network last.
NODES = ('icub_bridge', 'object_detector', 'head_tracker', 'grounding_net')
PARAMS_FILE = 'config/graph.yaml'
ALL_NODES = '/**'
ANY_NAMESPACE = '/**/'  # a section '/**/icub_bridge' reaches the node in any namespace (__ns)


def params_file() -> Path:
    return paths.share_file('icub_ros', PARAMS_FILE)


def load_params(path: str | Path | None = None) -> dict[str, dict]:
    """{node or '/**': {parameter: value}} of a params file ('/**/node' sections as 'node')."""
    import yaml  # PyYAML comes with the ROS packages
    raw = yaml.safe_load(Path(path or params_file()).read_text()) or {}
    return {node.removeprefix(ANY_NAMESPACE): dict((body or {}).get('ros__parameters', {}))
            for node, body in raw.items()}


def node_params(node: str, path: str | Path | None = None) -> dict:
    """The values `node` gets from the file: the '/**' section, then its own on top."""
    sections = load_params(path)
    return {**sections.get(ALL_NODES, {}), **sections.get(node, {})}


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv == ['nodes']:
        print('\n'.join(NODES))
    elif argv == ['params-file']:
        print(params_file())
    else:
        given = ' '.join(argv) or 'nothing'
        print(f"icub_ros.graph: takes 'nodes' or 'params-file', not {given!r} "
              '(usage: python -m icub_ros.graph {nodes,params-file})', file=sys.stderr)
        return 2
    return 0


if __name__ == '__main__':
    sys.exit(main())
