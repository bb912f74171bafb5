"""The viewer node as a process, without the rest of the graph: its topics, parameters, errors."""
import asyncio
import json
import re
import socket
import threading
import time

import aiohttp
import pytest
from rcl_interfaces.srv import DescribeParameters
from rosgraph import NodeProcess, wait_for
from std_msgs.msg import String

from icub_ros import qos

pytestmark = pytest.mark.graph
PICTURES = {'/icub/camera/image_raw', '/object_detector/segmented'}
SUBSCRIBED = {'/object_detector/target', '/object_detector/status', '/icub/joint_states',
              '/icub/right_arm/command', '/icub/head/command', '/grounding/status', '/grounding/teaching'}
PUBLISHED = {'/grounding/command', '/sim/object', '/grounding/teach'}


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


UNDO = '{"undo": true}'


async def next_reply(ws) -> dict:
    while True:
        msg = await ws.receive(timeout=10)
        if msg.type == aiohttp.WSMsgType.TEXT and json.loads(msg.data)['type'] == 'reply':
            return json.loads(msg.data)


async def undo_until_heard(ws, heard, timeout: float = 10.0) -> None:
    """Send undo requests until one reaches `heard`: the viewer's writer has then matched the
    test's reader (a volatile request sent before is lost, and discovery is not symmetric)."""
    deadline = time.monotonic() + timeout
    while not heard and time.monotonic() < deadline:
        await ws.send_str('{"type": "undo"}')
        assert (await next_reply(ws))['ok']
        await asyncio.sleep(0.5)
    assert heard, 'the viewer\'s grounding/teach writer never reached the test'


async def send_from_a_tab(url: str, messages, heard) -> list[dict]:
    """Each message (text) from one tab, once its requests reach `heard`; the viewer's replies."""
    async with aiohttp.ClientSession() as session:
        async with session.ws_connect(url.replace('http://', 'ws://') + 'ws') as ws:
            await undo_until_heard(ws, heard)
            replies = []
            for message in messages:
                await ws.send_str(message)
                replies.append(await next_reply(ws))
            return replies


def test_a_teach_request_is_published_and_a_malformed_one_is_one_warning_line(ros_env, graph, tmp_path):
    heard = graph.collect(String, '/grounding/teach', qos.COMMAND_QUEUE)
    viewer = start(ros_env, tmp_path)
    try:
        url = re.search(r'viewer at (http://\S+/)', viewer.log()).group(1)
        teach = '{"type": "teach", "word": "TAP", "tool": "HAMMER", "target": [-0.26, 0.14, 0.03]}'
        bad_target = teach.replace('0.14', 'NaN')
        replies = asyncio.run(send_from_a_tab(url, [bad_target, '[' * 1500, teach], heard))
        assert [r['ok'] for r in replies] == [False, False, True]
        requests = lambda: [msg.data for _, msg in heard if msg.data != UNDO]  # noqa: E731
        assert wait_for(requests, 10), viewer.log()
        assert requests() == [replies[2]['text']]
        assert json.loads(replies[2]['text']) == {'word': 'TAP', 'tool': 'HAMMER', 'target': [-0.26, 0.14, 0.03],
                                                  'iterative': False}
        assert viewer.alive()
        log = viewer.log()
        # Throttled (ThrottledWarnings): the second refusal came within the first one's period.
        assert len(re.findall(r'WARN.*refused a message from a tab', log)) == 1, log
        assert 'Traceback' not in log
    finally:
        assert viewer.stop() == 0, viewer.log()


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
