"""The viewer node as a process, without the rest of the graph: its topics, parameters, errors."""
import asyncio
import re
import socket
import threading

import aiohttp
import pytest
from rcl_interfaces.srv import DescribeParameters
from rosgraph import NodeProcess, wait_for

pytestmark = pytest.mark.graph
PICTURES = {'/icub/camera/image_raw', '/object_detector/segmented'}
SUBSCRIBED = {'/object_detector/target', '/object_detector/status', '/icub/joint_states',
              '/icub/right_arm/command', '/icub/head/command', '/grounding/status'}
PUBLISHED = {'/grounding/command', '/sim/object'}


def start(ros_env, tmp_path, *ros_args):
    viewer = NodeProcess('icub_viewer', ros_env, ['--ros-args', '-p', 'port:=0', *ros_args], tmp_path)
    assert wait_for(lambda: 'viewer at' in viewer.log() or not viewer.alive(), 30), viewer.log()
    return viewer


def subscribed(graph) -> set:
    return {t for t, _ in graph.node.get_subscriber_names_and_types_by_node('icub_viewer', '/')}


def topics_of(graph):
    """What the running viewer subscribes to and publishes, once its readers are discovered."""
    node = graph.node
    assert wait_for(lambda: 'icub_viewer' in node.get_node_names(), 10)
    wait_for(lambda: len(subscribed(graph)) >= len(SUBSCRIBED), 10)
    published = {t for t, _ in node.get_publisher_names_and_types_by_node('icub_viewer', '/')}
    return subscribed(graph), published


class Tab:
    """A WebSocket client on the viewer's page socket, held open in a thread of its own."""

    def __init__(self, url: str):
        self.closing = threading.Event()
        self.thread = threading.Thread(target=asyncio.run, args=(self._hold(url),), daemon=True)
        self.thread.start()

    async def _hold(self, url):
        async with aiohttp.ClientSession() as session:
            async with session.ws_connect(url.replace('http://', 'ws://') + 'ws') as ws:
                while not self.closing.is_set():
                    try:
                        await ws.receive(timeout=0.1)
                    except asyncio.TimeoutError:
                        pass

    def close(self):
        self.closing.set()
        self.thread.join(5)


def test_it_uses_the_contracts_topics_and_follows_a_remapping(ros_env, graph, tmp_path):
    viewer = start(ros_env, tmp_path)
    try:
        topics, published = topics_of(graph)
        assert SUBSCRIBED <= topics and PUBLISHED <= published
        assert not PICTURES & topics  # no tab open: the pictures are not even copied here
    finally:
        assert viewer.stop() == 0, viewer.log()
    viewer = start(ros_env, tmp_path, '-r', 'icub/joint_states:=/other_robot/joint_states')
    try:
        topics, _ = topics_of(graph)
        assert '/other_robot/joint_states' in topics and '/icub/joint_states' not in topics
    finally:
        viewer.stop()


def test_the_pictures_are_subscribed_to_while_a_tab_is_open(ros_env, graph, tmp_path):
    viewer = start(ros_env, tmp_path)
    try:
        url = re.search(r'viewer at (http://\S+/)', viewer.log()).group(1)
        topics_of(graph)
        tab = Tab(url)
        assert wait_for(lambda: PICTURES <= subscribed(graph), 10), subscribed(graph)
        tab.close()
        # Not at once (a reloaded page keeps them), but within the grace period and a bit.
        assert PICTURES <= subscribed(graph)
        assert wait_for(lambda: not PICTURES & subscribed(graph), 15), subscribed(graph)
    finally:
        viewer.stop()


def test_every_parameter_is_described(ros_env, graph, tmp_path):
    viewer = start(ros_env, tmp_path)
    try:
        client = graph.node.create_client(DescribeParameters, '/icub_viewer/describe_parameters')
        assert client.wait_for_service(10)
        names = ['host', 'port', 'window_s', 'plot_rate', 'camera_rate', 'segmented_rate', 'niceness',
                 'jpeg_quality', 'dataset', 'lexicon_path']
        future = client.call_async(DescribeParameters.Request(names=names))
        assert wait_for(future.done, 10)
        descriptors = future.result().descriptors
        assert [d.name for d in descriptors] == names
        assert all(d.description for d in descriptors)
        port = descriptors[1].integer_range[0]
        assert (port.from_value, port.to_value) == (0, 65535)
    finally:
        viewer.stop()


def test_a_bad_port_or_a_taken_one_is_one_fatal_line(ros_env, tmp_path):
    viewer = start(ros_env, tmp_path, '-p', 'port:=70000')
    assert wait_for(lambda: not viewer.alive(), 15)
    assert viewer.stop() == 2 and re.search(r'FATAL.*cannot start:.*port', viewer.log()), viewer.log()
    with socket.socket() as taken:
        taken.bind(('127.0.0.1', 0))
        taken.listen()
        port = taken.getsockname()[1]
        viewer = NodeProcess('icub_viewer', ros_env, ['--ros-args', '-p', f'port:={port}'], tmp_path)
        assert wait_for(lambda: not viewer.alive(), 30)
        assert viewer.stop() == 2, viewer.log()
        assert f'cannot start: cannot serve on 127.0.0.1:{port}' in viewer.log()
        assert 'Traceback' not in viewer.log()
