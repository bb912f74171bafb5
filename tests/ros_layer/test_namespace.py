"""The graph in a namespace (__ns:=/robot1): relative topic names follow it, nothing of the
graph is left at the root, and a command executes there as at the root."""
import pytest
from livegraph import LiveGraph, default_checkpoint
from rosgraph import ROOT

from grounding_lab.data import load_dataset

pytestmark = pytest.mark.graph
NAMESPACE = '/robot1'
GRAPH_TOPICS = ('icub/joint_states', 'icub/camera/image_raw', 'icub/right_arm/command', 'sim/object',
                'object_detector/features', 'grounding/command', 'grounding/status')


def test_the_graph_runs_in_a_namespace(ros_env, ros_context, tmp_path):
    dataset = load_dataset(ROOT / 'data' / 'dataset_v1.json')
    graph = LiveGraph(ros_env, default_checkpoint(), tmp_path, namespace=NAMESPACE)
    try:
        graph.wait_until_up()
        topics = {name for name, _ in graph.client.node.get_topic_names_and_types()}
        for relative in GRAPH_TOPICS:
            assert f'{NAMESPACE}/{relative}' in topics, sorted(topics)
            assert f'/{relative}' not in topics, f'/{relative} is outside the namespace'
        graph.place('KNIFE', dataset['features']['KNIFE'])
        statuses = graph.say('USE KNIFE')
        assert statuses[-1]['state'] == 'done', statuses
        assert statuses[-1]['nearest_action'] == 'CHOP', statuses[-1]['dtw']
    finally:
        graph.close()
