"""config/graph.yaml against the nodes: every key is a parameter its node declares, with the
declared type, and the system rule it states holds; every parameter has a description. The
model files layered on it (config/many_to_many.yaml, scripts/run_graph.sh and demo.sh
--model) are held to the same rule, the viewer's section (demo.sh --view) included."""
import pytest
from rclpy.parameter import Parameter
from rosgraph import ROOT

from grounding_net.runner import RunnerConfig
from icub_graph.launch import GraphConfig
from icub_ros.graph import ALL_NODES, NODES, load_params, params_file

pytestmark = pytest.mark.graph  # builds each node in this process (PyBullet, the model)

VIEWER = 'icub_viewer'          # not one of the graph's NODES: demo.sh --view starts it beside them
ADAPTER = 'icub_real_adapter'   # the bridge's stand-in on a real robot (config/real_icub.yaml)
MODEL_FILES = sorted((ROOT / 'config').glob('*.yaml'))
PARAMS_FILES = [None] + [f for f in MODEL_FILES if f.name != 'graph.yaml']  # None: config/graph.yaml


def node_class(name):
    if name == VIEWER:
        from icub_viewer.node import ViewerNode

        class FreePortViewer(ViewerNode):
            """The real viewer on a free port (0), so it never collides with one already serving."""
            def declare_parameter(self, parameter, value=None, *args, **kwargs):
                return super().declare_parameter(parameter, 0 if parameter == 'port' else value, *args, **kwargs)
        return FreePortViewer
    if name == ADAPTER:
        from icub_real_adapter.adapter import PUBLISHED
        from icub_real_adapter.node import ICubRealAdapter

        class DriverlessAdapter(ICubRealAdapter):
            """The adapter's parameters as it declares them, its start-up with the driver left out."""
            def _start_driver(self, prefix, mode):
                return list(PUBLISHED)
        return DriverlessAdapter
    if name == 'icub_bridge':
        from icub_bridge.node import ICubBridge
        return ICubBridge
    if name == 'object_detector':
        from object_detector.node import ObjectDetectorNode
        return ObjectDetectorNode
    if name == 'head_tracker':
        from head_tracker.node import HeadTrackerNode
        return HeadTrackerNode
    from grounding_net.node import GroundingNode
    return GroundingNode


@pytest.fixture(scope='module')
def declared(ros_context):
    """{node: {parameter: (type, descriptor)}} as each node declares them at start."""
    out = {}
    for name in NODES + (VIEWER, ADAPTER):
        node = node_class(name)()
        try:
            out[name] = {p: (node.get_parameter(p).type_, node.describe_parameter(p))
                         for p in node._parameters if p != 'use_sim_time'}
        finally:
            node.destroy_node()
    return out


@pytest.mark.parametrize('path', PARAMS_FILES, ids=lambda p: p.name if p else 'graph.yaml')
def test_every_key_of_a_node_section_is_a_parameter_it_declares_with_that_type(declared, path):
    sections, name = load_params(path), path or params_file()
    assert set(sections) - {ALL_NODES} <= set(declared), f'{name} names unknown nodes'
    for node, values in sections.items():
        if node == ALL_NODES:
            continue
        for key, value in values.items():
            assert key in declared[node], f'{name}: {node} declares no parameter {key!r}'
            assert declared[node][key][0] == Parameter.Type.from_parameter_value(value), (name, node, key)


@pytest.mark.parametrize('path', PARAMS_FILES, ids=lambda p: p.name if p else 'graph.yaml')
def test_every_shared_key_is_declared_by_at_least_two_nodes_with_that_type(declared, path):
    for key, value in load_params(path).get(ALL_NODES, {}).items():
        if key == 'use_sim_time':
            assert isinstance(value, bool)  # rclpy's own parameter: every node has it
            continue
        users = [node for node in NODES if key in declared[node]]
        assert len(users) >= 2, f'{key!r} is shared in {params_file()} but only {users} declare it'
        for node in users:
            assert declared[node][key][0] == Parameter.Type.from_parameter_value(value), (node, key)


def test_every_parameter_has_a_description_and_start_only_ones_are_read_only(declared):
    for node, parameters in declared.items():
        for key, (_type, descriptor) in parameters.items():
            assert descriptor.description, f'{node}.{key} has no description'
            assert descriptor.read_only, f'{node}.{key}: read at start only, so it must be read-only'


def parameter(args, name):
    values = [a.split(':=', 1)[1] for a in args if a.startswith(f'{name}:=')]
    return float(values[-1])


@pytest.mark.parametrize('asked', [None, 0.45])
def test_the_arm_moves_in_two_thirds_of_the_network_step_the_graph_is_started_with(asked):
    config = GraphConfig(step_period=asked)
    step = parameter(config.arguments('grounding_net'), 'step_period')
    assert step == (asked or RunnerConfig().step_period)   # the step period's one home: the runner
    assert parameter(config.arguments('icub_bridge'), 'arm_move_time') == pytest.approx(step * 2 / 3, abs=1e-3)


def test_a_params_file_that_sets_the_step_period_moves_the_arm_time_with_it(tmp_path):
    mine = tmp_path / 'mine.yaml'
    mine.write_text('/**/grounding_net:\n  ros__parameters:\n    step_period: 0.6\n')
    config = GraphConfig(user_params=mine)
    assert parameter(config.arguments('grounding_net'), 'step_period') == 0.6
    assert parameter(config.arguments('icub_bridge'), 'arm_move_time') == pytest.approx(0.4)


def test_neither_the_step_period_nor_the_arm_time_is_written_in_the_graph_file():
    sections = load_params()
    assert 'step_period' not in sections.get('grounding_net', {})
    assert 'arm_move_time' not in sections.get('icub_bridge', {})


def test_a_runtime_parameter_change_is_refused_with_the_reason(graph, ros_env, tmp_path):
    """What `ros2 param set /head_tracker deadband_px 9.0` does: a SetParameters call."""
    from rcl_interfaces.srv import SetParameters
    from rosgraph import NodeProcess, wait_for
    process = NodeProcess('head_tracker', ros_env, log_dir=tmp_path)
    try:
        client = graph.node.create_client(SetParameters, '/head_tracker/set_parameters')
        assert client.wait_for_service(timeout_sec=30), process.log()
        future = client.call_async(SetParameters.Request(
            parameters=[Parameter('deadband_px', value=9.0).to_parameter_msg()]))
        assert wait_for(future.done, 10)
        result = future.result().results[0]
        assert not result.successful
        assert 'read-only' in result.reason and 'deadband_px' in result.reason, result.reason
    finally:
        process.stop()
