"""The viewer's web server alone (no ROS graph): real aiohttp on loopback, real clients."""
import asyncio
import base64
import json
import os
import re
import socket
import time

import aiohttp
import pytest

from icub_viewer.server import ROWS_PERIOD_S, STATIC_DIR, ServerStartError, ViewerServer

TOOLS = ('KNIFE', 'HAMMER')
FRAME = b'\x00' + bytes(100_000)  # a camera frame the size of a big JPEG


@pytest.fixture
def server():
    requests, logs, warnings = [], [], []
    viewer = ViewerServer('127.0.0.1', 0, TOOLS, requests.append, window_rows=50,
                          hello={'tools': list(TOOLS), 'arm_joints': [], 'head_joints': [], 'window_s': 10},
                          log=logs.append, send_timeout=2.0, warn=warnings.append)
    viewer.start()
    viewer.requests, viewer.logs, viewer.warnings = requests, logs, warnings
    yield viewer
    viewer.stop()


def ws_url(server):
    return server.url.replace('http://', 'ws://') + 'ws'


async def receive_until(ws, predicate, timeout=5.0):
    """Messages (JSON decoded, or bytes) until one satisfies predicate; returns them all."""
    seen = []
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        msg = await ws.receive(timeout=max(0.01, deadline - time.monotonic()))
        value = msg.data if msg.type == aiohttp.WSMsgType.BINARY else json.loads(msg.data)
        seen.append(value)
        if predicate(value):
            return seen
    raise AssertionError(f'not received; got {seen[-5:]}')


def test_the_page_and_its_files_are_served_locally(server):
    async def scenario():
        async with aiohttp.ClientSession() as session:
            async with session.get(server.url) as page:
                html = await page.text()
            scripts = re.findall(r'src="([^"]+)"|href="([^"]+)"', html)
            for src, href in scripts:
                async with session.get(server.url.rstrip('/') + (src or href)) as response:
                    assert response.status == 200, src or href
            return html
    assert 'iCub viewer' in asyncio.run(scenario())
    for path in STATIC_DIR.iterdir():  # nothing from a CDN or anywhere else
        assert not re.search(r'(https?:)?//[a-z0-9.-]+\.[a-z]{2,}', path.read_text()), path.name


def test_it_listens_on_loopback_only_by_default(server):
    port = int(server.url.rsplit(':', 1)[1].strip('/'))
    assert server.url == f'http://127.0.0.1:{port}/'
    with pytest.raises(OSError):  # another address of this machine (all of 127/8 is local)
        socket.create_connection(('127.0.0.2', port), timeout=2).close()


def test_a_taken_port_is_one_clear_error(server):
    port = int(server.url.rsplit(':', 1)[1].strip('/'))
    other = ViewerServer('127.0.0.1', port, TOOLS, print, 10, {}, log=lambda _m: None)
    with pytest.raises(ServerStartError, match=f'cannot serve on 127.0.0.1:{port}'):
        other.start()


def test_two_tabs_both_get_frames_and_each_its_own_replies(server):
    async def scenario():
        async with aiohttp.ClientSession() as session:
            first = await session.ws_connect(ws_url(server))
            second = await session.ws_connect(ws_url(server))
            for ws in (first, second):
                await receive_until(ws, lambda m: isinstance(m, dict) and m['type'] == 'hello')
            server.offer('camera', b'\x00abc')
            got = [await receive_until(ws, lambda m: m == b'\x00abc') for ws in (first, second)]
            await first.send_str(json.dumps({'type': 'command', 'text': 'USE KNIFE'}))
            await second.send_str(json.dumps({'type': 'tool', 'tool': 'hammer'}))
            replies = [(await receive_until(ws, lambda m: isinstance(m, dict) and m['type'] == 'reply'))[-1]
                       for ws in (first, second)]
            await first.close()
            await second.close()
            return got, replies
    got, replies = asyncio.run(scenario())
    assert all(g[-1] == b'\x00abc' for g in got)
    assert replies[0] == {'type': 'reply', 'ok': True, 'kind': 'command', 'text': 'USE KNIFE'}
    assert replies[1] == {'type': 'reply', 'ok': True, 'kind': 'tool', 'text': 'HAMMER'}
    assert [(r.kind, r.text) for r in server.requests] == [('command', 'USE KNIFE'), ('tool', 'HAMMER')]


def test_joint_rows_reach_a_tab_in_order_and_in_a_few_batches(server):
    # 40 rows at about 100 a second: one message per ROWS_PERIOD_S, not one per row, none lost.
    async def scenario():
        async with aiohttp.ClientSession() as session:
            ws = await session.ws_connect(ws_url(server))
            await receive_until(ws, lambda m: isinstance(m, dict) and m['type'] == 'hello')
            start = time.monotonic()
            for t in range(40):
                server.offer_row([t])
                await asyncio.sleep(0.01)
            seen = await receive_until(ws, lambda m: isinstance(m, dict) and m['type'] == 'joints'
                                       and m['rows'][-1] == [39])
            elapsed = time.monotonic() - start
            await ws.close()
            return [m['rows'] for m in seen if isinstance(m, dict) and m['type'] == 'joints'], elapsed
    batches, elapsed = asyncio.run(scenario())
    assert [row for batch in batches for row in batch] == [[t] for t in range(40)]
    # A batch per period while the rows came (about 0.45 s: 3 or 4), however slow the machine.
    assert len(batches) <= elapsed / ROWS_PERIOD_S + 2 < 40, ([len(b) for b in batches], elapsed)


def test_malformed_messages_get_a_reason_and_publish_nothing(server):
    async def scenario():
        async with aiohttp.ClientSession() as session:
            ws = await session.ws_connect(ws_url(server))
            reasons = []
            for raw in ('not json', '{"type": "tool", "tool": "SPOON"}', b'\x01\x02'):
                await (ws.send_bytes(raw) if isinstance(raw, bytes) else ws.send_str(raw))
                reply = (await receive_until(ws, lambda m: isinstance(m, dict) and m['type'] == 'reply'))[-1]
                reasons.append((reply['ok'], reply['reason']))
            await ws.close()
            return reasons
    reasons = asyncio.run(scenario())
    assert [ok for ok, _ in reasons] == [False] * 3
    assert 'not JSON' in reasons[0][1] and "unknown tool 'SPOON'" in reasons[1][1]
    assert 'binary messages are not accepted' in reasons[2][1]
    assert server.requests == []
    assert server.warnings == [f'refused a message from a tab: {reason}' for _, reason in reasons]


def test_a_teach_and_an_undo_request_are_answered_with_what_goes_to_word_teacher(server):
    teach = {'type': 'teach', 'word': 'tap', 'tool': 'HAMMER', 'target': [-0.26, 0.14, 0.03], 'iterative': False}
    async def scenario():
        async with aiohttp.ClientSession() as session:
            ws = await session.ws_connect(ws_url(server))
            replies = []
            for message in (teach, {'type': 'undo'}, {**teach, 'target': [0, 0]}):
                await ws.send_str(json.dumps(message))
                replies.append((await receive_until(ws, lambda m: isinstance(m, dict) and m['type'] == 'reply'))[-1])
            await ws.close()
            return replies
    replies = asyncio.run(scenario())
    request = {'word': 'TAP', 'tool': 'HAMMER', 'target': [-0.26, 0.14, 0.03], 'iterative': False}
    assert [(r['kind'], json.loads(r['text'])) for r in replies[:2]] == [('teach', request), ('undo', {'undo': True})]
    assert [(r.kind, json.loads(r.text)) for r in server.requests] == [('teach', request), ('undo', {'undo': True})]
    assert not replies[2]['ok'] and '"target" must be three finite numbers' in replies[2]['reason']
    assert len(server.warnings) == 1


def test_a_flood_of_requests_is_cut_to_the_budget(server):
    async def scenario():
        async with aiohttp.ClientSession() as session:
            ws = await session.ws_connect(ws_url(server))
            for _ in range(20):
                await ws.send_str(json.dumps({'type': 'command', 'text': 'USE KNIFE'}))
            seen = []
            while sum(1 for m in seen if isinstance(m, dict) and m['type'] == 'reply') < 20:
                seen += await receive_until(ws, lambda m: isinstance(m, dict) and m['type'] == 'reply')
            await ws.close()
            return [m for m in seen if isinstance(m, dict) and m['type'] == 'reply']
    replies = asyncio.run(scenario())
    assert sum(r['ok'] for r in replies) <= 6  # a burst of 5, plus what refilled meanwhile
    assert any('too many requests' in r.get('reason', '') for r in replies)


def test_another_sites_page_may_not_open_the_socket(server):
    async def scenario():
        async with aiohttp.ClientSession() as session:
            with pytest.raises(aiohttp.WSServerHandshakeError) as err:
                await session.ws_connect(ws_url(server), origin='http://example.org')
            return err.value.status
    assert asyncio.run(scenario()) == 403


def stalled_tab(url: str) -> socket.socket:
    """A WebSocket client that completes the handshake and then never reads a byte."""
    host, port = url.split('//')[1].split('/')[0].split(':')
    sock = socket.create_connection((host, int(port)))
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    key = base64.b64encode(os.urandom(16)).decode()
    sock.sendall((f'GET /ws HTTP/1.1\r\nHost: {host}:{port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n'
                  f'Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n').encode())
    assert b' 101 ' in sock.recv(4096)
    return sock


def test_a_stalled_tab_loses_frames_blocks_nobody_and_is_closed(server):
    stalled = stalled_tab(server.url)
    try:
        async def scenario():
            async with aiohttp.ClientSession() as session:
                ws = await session.ws_connect(ws_url(server))
                offer_s, received = [], 0
                for i in range(100):  # 10 MB at 50 frames/s: far more than the stalled socket holds
                    started = time.perf_counter()
                    server.offer('camera', FRAME[:-1] + bytes([i]))
                    offer_s.append(time.perf_counter() - started)
                    await asyncio.sleep(0.02)
                    while True:
                        try:
                            msg = await ws.receive(timeout=0.001)
                        except asyncio.TimeoutError:
                            break
                        received += msg.type == aiohttp.WSMsgType.BINARY
                await ws.close()
                return max(offer_s), received
        slowest_offer, received = asyncio.run(scenario())
        assert slowest_offer < 0.01  # offering never waits on a tab
        assert received >= 80  # the reading tab got (nearly) every frame meanwhile
        closed = lambda: [line for line in server.logs if line.startswith('tab closed')]
        deadline = time.monotonic() + 10
        while len(closed()) < 2 and time.monotonic() < deadline:  # the send timeout is 2 s
            time.sleep(0.05)
        assert any('closing a tab that took nothing' in line for line in server.logs), server.logs
        closed = closed()
        assert len(closed) == 2, server.logs
        dropped = max(int(re.search(r'dropped for it: (\d+)', line).group(1)) for line in closed)
        assert dropped > 50  # the stalled tab's frames were replaced, not queued
    finally:
        stalled.close()


def test_the_server_stops_promptly_with_a_stalled_tab_open():
    viewer = ViewerServer('127.0.0.1', 0, TOOLS, print, 10, {}, log=lambda _m: None)
    viewer.start()
    stalled = stalled_tab(viewer.url)
    try:
        for i in range(50):
            viewer.offer('camera', FRAME[:-1] + bytes([i]))
        time.sleep(0.5)
        started = time.monotonic()
        viewer.stop()
        assert time.monotonic() - started < 5.0
        assert not viewer._thread.is_alive()
    finally:
        stalled.close()
