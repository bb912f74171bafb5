"""The viewer page in a real browser (headless Chromium) against the live four-node graph."""
import json
import re
import time

import pytest
from livegraph import LiveGraph, default_checkpoint
from rosgraph import ROOT, NodeProcess, wait_for
from std_msgs.msg import String

from icub_graph.settle import PlacementWatch
from icub_ros import qos

pytestmark = pytest.mark.graph
FEATURES = json.loads((ROOT / 'data' / 'dataset_v1.json').read_text())['features']
SCREENSHOT = ROOT / 'out' / 'viewer.png'


@pytest.fixture(scope='module')
def live(ros_env, ros_context, tmp_path_factory):
    graph = LiveGraph(ros_env, default_checkpoint(), tmp_path_factory.mktemp('graph-logs'))
    try:
        graph.wait_until_up()
        yield graph
    finally:
        graph.close()


@pytest.fixture(scope='module')
def viewer_url(live, ros_env, tmp_path_factory):
    # Niceness 0, not the node's default 10: the tests assert a page rate (5 Hz or more), and a
    # niced node yields that rate to whatever else runs, here the graph, Chromium and pytest on
    # two cores (it heard camera 4.5/s, joint states 28/s in the flake docs/viewer.md records).
    viewer = NodeProcess('icub_viewer', ros_env, ['--ros-args', '-p', 'port:=0', '-p', 'niceness:=0'],
                         tmp_path_factory.mktemp('viewer-logs'))
    try:
        found = wait_for(lambda: re.search(r'viewer at (http://127\.0\.0\.1:\d+/)', viewer.log()), 30)
        assert found, 'the viewer logged no URL:\n' + viewer.log()
        yield found.group(1)
        assert viewer.alive(), viewer.log()  # no tab, slow, closed or malformed, took it down
        assert 'Traceback' not in viewer.log()
    finally:
        viewer.stop()


@pytest.fixture(scope='module')
def browser():
    from icub_viewer.browser import headless_chromium
    with headless_chromium() as context:
        yield context


@pytest.fixture(scope='module')
def page(browser, viewer_url):
    tab = browser.new_page()
    errors = []
    tab.on('pageerror', lambda err: errors.append(str(err)))
    tab.goto(viewer_url)
    yield tab
    assert errors == []  # the page's script never threw


def stats(tab) -> dict:
    return tab.evaluate('({...window.viewerStats, frameTimes: undefined})')


def wait_for_text(tab, selector: str, fragment: str, timeout: float = 40.0) -> str:
    if not wait_for(lambda: fragment in tab.inner_text(selector), timeout, interval=0.2):
        raise AssertionError(f'{selector} never showed {fragment!r}; it shows {tab.inner_text(selector)!r}')
    return tab.inner_text(selector)


def camera_rate(tab, seconds: float = 3.0) -> float:
    before = stats(tab)['cameraFrames']
    tab.wait_for_timeout(seconds * 1000)
    return (stats(tab)['cameraFrames'] - before) / seconds


def page_floor(tab) -> float:
    """The page rate a test asserts: 5 Hz, or half the camera rate the viewer hears where the
    graph makes fewer frames. On two saturated cores the bridge's render worker yields to the
    control path (docs/viewer.md: the page's frame rate falls, the graph does not), so the
    camera itself may come at 5-6 Hz; the page must still draw what it is sent, and a frozen or
    broken picture path fails either way. The absolute page rate is the benchmark's."""
    heard = re.search(r'hears camera ([\d.]+)/s', tab.inner_text('#rates'))
    assert heard and float(heard.group(1)) >= 1.0, f'no camera reaches the viewer: {tab.inner_text("#rates")}'
    return min(5.0, 0.5 * float(heard.group(1)))


def wait_until_seen(live, tool: str, since: float, timeout: float = 20.0):
    """The detector settles on exactly the tool's features after `since` (a placement made on the
    page): the harness's one rule (icub_graph.settle), fed what the client heard."""
    def settled():
        heard = list(live.features)
        before = [values for t, values in heard if t < since]
        watch = PlacementWatch(since, before[-1] if before else None, FEATURES[tool])
        return any(watch.on_features(t, values) for t, values in heard if t >= since)
    assert wait_for(settled, timeout), f'the detector did not settle on {tool}'


def test_the_page_loads_and_draws_the_camera_live(page):
    assert page.title() == 'iCub viewer'
    wait_for_text(page, '#connection', 'live', 10)
    assert 'KNIFE' in page.inner_text('#tool-picker')
    assert len(page.query_selector_all('#joint-plots canvas')) == 9  # 7 arm and 2 head joints
    assert wait_for(lambda: stats(page)['cameraFrames'] > 0, 10)
    rate = camera_rate(page)
    assert rate >= page_floor(page), page.inner_text('#rates')


def test_the_tool_picker_places_a_tool_and_the_caption_names_what_is_seen(page, live):
    since = time.monotonic()
    page.select_option('#tool-picker', 'KNIFE')
    page.click('#tool-form button')
    wait_for_text(page, '#reply', 'placed KNIFE', 5)
    wait_until_seen(live, 'KNIFE', since)
    caption = wait_for_text(page, '#seen', 'sees:', 10)
    assert re.search(r'sees: (small|big) \w+ \w+', caption), caption


def test_a_command_typed_in_the_box_executes_and_done_chop_appears(page, live):
    live.place('KNIFE', FEATURES['KNIFE'])  # again, so this test stands alone
    before = stats(page)
    since = time.time()
    page.fill('#command-box', 'USE KNIFE')
    page.press('#command-box', 'Enter')
    pressed = time.monotonic()
    headline = wait_for_text(page, '#status-now', 'done \u2192 CHOP', 40)
    after = stats(page)
    distinct_hz = (after['distinctFrames'] - before['distinctFrames']) / (time.monotonic() - pressed)
    frames, paints = (after[k] - before[k] for k in ('cameraFrames', 'cameraPaints'))
    page.wait_for_timeout(1500)  # the joint plots show the arm going home, too
    SCREENSHOT.parent.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(SCREENSHOT), full_page=True)
    assert SCREENSHOT.stat().st_size > 20_000
    assert headline.startswith('"USE KNIFE"')
    final = live.wait_final('USE KNIFE', since - 1)[-1]  # what the graph itself said
    assert final['state'] == 'done' and final['nearest_action'] == 'CHOP'
    log = page.inner_text('#status-log')
    assert 'accepted' in log and 'executing 12 of 12' in log
    title = page.inner_text('#trajectory-title')
    assert 'USE KNIFE' in title and 'trained CHOP' in title
    # While the arm moves the picture itself changes (a still scene renders the same bytes).
    assert distinct_hz >= page_floor(page), page.inner_text('#rates')
    # The camera is painted once per picture, with its own frame's outline and target (the
    # detector's targets come at 15 Hz: a paint per message would be two or three a picture).
    assert paints <= frames + 1, (paints, frames)


@pytest.mark.parametrize('text, fragment', [('', 'empty command'), ('FLY KITE', 'unknown words FLY, KITE')])
def test_an_empty_or_unknown_command_shows_its_rejection(page, text, fragment):
    page.fill('#command-box', text)
    page.click('#command-form button')
    headline = wait_for_text(page, '#status-now', fragment, 10)
    assert 'rejected' in headline


def test_two_tabs_work_at_once_and_a_malformed_message_gets_a_reason(page, browser, viewer_url, live):
    second = browser.new_page()
    second.goto(viewer_url)
    wait_for_text(second, '#connection', 'live', 10)
    assert camera_rate(second, 2.0) >= page_floor(second) and camera_rate(page, 2.0) >= page_floor(page)
    assert 'done \u2192 CHOP' in second.inner_text('#status-log')  # the history, for a late tab
    replies = second.evaluate('''async () => {
        const ws = new WebSocket(`ws://${location.host}/ws`);
        const replies = [];
        await new Promise(ok => { ws.onopen = ok; });
        const done = new Promise(ok => { ws.onmessage = e => {
            if (typeof e.data !== 'string') return;
            const m = JSON.parse(e.data);
            if (m.type === 'reply') { replies.push(m); if (replies.length === 3) ok(); } }; });
        ws.send('USE KNIFE');
        ws.send(JSON.stringify({type: 'tool', tool: 'SPOON'}));
        ws.send(JSON.stringify({type: 'command', text: 42}));
        await done;
        ws.close();
        return replies;
    }''')
    assert [r['ok'] for r in replies] == [False, False, False]
    assert 'not JSON' in replies[0]['reason']
    assert "unknown tool 'SPOON'" in replies[1]['reason']
    assert '"text" must be a string' in replies[2]['reason']
    second.close()  # a tab closed mid-stream: the other goes on
    assert camera_rate(page, 2.0) >= page_floor(page)
    assert live.alive()


def undo_until_heard(tab, requests, clicks: int = 20) -> None:
    """Click Undo until an undo is heard: the viewer's writer then reaches the test's new reader
    (a request sent before that is lost, as a volatile message is). No word_teacher runs here,
    so an undo changes nothing."""
    for _ in range(clicks):
        tab.click('#teach-undo')
        if wait_for(lambda: {'undo': True} in requests(), 0.5):
            return
    raise AssertionError(f'no undo reached grounding/teach after {clicks} clicks')


def test_the_teach_form_sends_word_teachers_request_and_the_lesson_panel_follows(page, live):
    heard = live.client.collect(String, live.topic('grounding/teach'), qos.COMMAND_QUEUE)
    requests = lambda: [json.loads(msg.data) for _, msg in heard]  # noqa: E731
    undo_until_heard(page, requests)
    wait_for_text(page, '#teach-reply', 'asked to undo the last lesson', 5)
    page.fill('#teach-word', 'tap')
    page.select_option('#teach-tool', 'HAMMER')
    for box, value in (('#teach-x', '-0.26'), ('#teach-y', 'left'), ('#teach-z', '0.03')):
        page.fill(box, value)
    page.click('#teach-form button[type=submit]')
    wait_for_text(page, '#teach-reply', 'not sent: target y must be a number', 5)
    page.fill('#teach-y', '0.14')
    page.check('#teach-iterative')
    page.fill('#teach-abstract', 'make')
    page.click('#teach-form button[type=submit]')
    wait_for_text(page, '#teach-reply', 'asked to teach TAP with the HAMMER', 5)
    lessons = lambda: [r for r in requests() if r != {'undo': True}]  # noqa: E731
    assert wait_for(lessons, 5)
    assert lessons() == [  # the typo sent nothing
        {'word': 'TAP', 'tool': 'HAMMER', 'target': [-0.26, 0.14, 0.03], 'iterative': True, 'abstract': 'MAKE'}]
    # A lesson's statuses, as word_teacher words them: transient local, so heard however late.
    teaching = live.client.publisher(String, live.topic('grounding/teaching'), qos.STATUS)
    for status in ({'state': 'demonstrating', 'word': 'TAP', 'command': 'TAP HAMMER', 'abstract': 'MAKE',
                    'step': 0, 'steps': 12},
                   {'state': 'demonstrating', 'word': 'TAP', 'step': 4, 'steps': 12}):
        teaching.publish(String(data=json.dumps({**status, 'stamp': time.time()})))
    wait_for_text(page, '#lesson-now', 'demonstrating TAP HAMMER: step 4 of 12', 10)
    assert page.eval_on_selector('#lesson-progress', 'bar => [bar.hidden, bar.value, bar.max]') == [False, 4, 12]
    assert page.inner_text('#lesson-count') == '4 of 12 steps'
