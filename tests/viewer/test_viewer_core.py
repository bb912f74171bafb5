"""The viewer's pure parts, without a graph: request checks, mailboxes, views, the lesson panel."""
import asyncio
import json

import cv2
import numpy as np
import pytest

from icub_viewer.hub import Hub, Mailbox
from icub_viewer.protocol import ClientMessageError, parse_client_message
from icub_viewer.views import (
    PLOTTED_JOINTS,
    JointSampler,
    LessonView,
    PictureOverlays,
    RateGate,
    StatusLog,
    blob_outline,
    detector_view,
    status_line,
    trajectory_view,
)

TOOLS = ('KNIFE', 'HAMMER')


@pytest.mark.parametrize('raw, kind, text', [
    ('{"type": "command", "text": "USE KNIFE"}', 'command', 'USE KNIFE'),
    ('{"type": "command", "text": ""}', 'command', ''),  # grounding_net rejects it, with its reason
    ('{"type": "tool", "tool": "hammer "}', 'tool', 'HAMMER'),
    ('{"type": "tool", "tool": "NONE"}', 'tool', 'NONE'),
])
def test_well_formed_requests_are_accepted(raw, kind, text):
    request = parse_client_message(raw, TOOLS)
    assert (request.kind, request.text) == (kind, text)


@pytest.mark.parametrize('raw, fragment', [
    (b'\x00\x01', 'binary messages are not accepted'),
    ('USE KNIFE', 'not JSON'),
    ('[1, 2]', 'expected a JSON object, got list'),
    ('{"text": "USE KNIFE"}', "unknown message type None"),
    ('{"type": "shutdown"}', "unknown message type 'shutdown'"),
    ('{"type": "command", "text": 5}', '"text" must be a string, got int'),
    ('{"type": "command"}', '"text" must be a string, got NoneType'),
    ('{"type": "command", "text": "USE KNIFE", "x": 1}', 'unexpected fields x'),
    ('{"type": "command", "text": "USE\\u0000KNIFE"}', 'control characters'),
    (json.dumps({'type': 'command', 'text': 'A' * 201}), 'too long (at most 200)'),
    ('x' * 3000, 'message of 3000 characters is too long'),
    ('{"type": "tool", "tool": "SPOON"}', "unknown tool 'SPOON'; known tools: KNIFE, HAMMER, NONE"),
    ('{"type": ["command"], "text": "USE KNIFE"}', "unknown message type ['command']"),
    ('[' * 1500, 'nested too deep'),
])
def test_malformed_requests_are_refused_with_a_reason(raw, fragment):
    with pytest.raises(ClientMessageError) as err:
        parse_client_message(raw, TOOLS)
    assert fragment in str(err.value)


def teach(**fields) -> str:
    message = {'type': 'teach', 'word': 'tap', 'tool': 'hammer', 'target': [-0.26, 0.14, 0.03], **fields}
    return json.dumps({k: v for k, v in message.items() if v is not OMIT})


OMIT = object()


@pytest.mark.parametrize('raw, request_json', [
    (teach(), {'word': 'TAP', 'tool': 'HAMMER', 'target': [-0.26, 0.14, 0.03], 'iterative': False}),
    (teach(iterative=True, abstract=' make ', target=[0, 1, -2]),
     {'word': 'TAP', 'tool': 'HAMMER', 'target': [0.0, 1.0, -2.0], 'iterative': True, 'abstract': 'MAKE'}),
    (teach(abstract=''), {'word': 'TAP', 'tool': 'HAMMER', 'target': [-0.26, 0.14, 0.03], 'iterative': False}),
    (teach(abstract=None), {'word': 'TAP', 'tool': 'HAMMER', 'target': [-0.26, 0.14, 0.03], 'iterative': False}),
    ('{"type": "undo"}', {'undo': True}),
])
def test_a_teach_or_undo_message_becomes_word_teachers_request(raw, request_json):
    request = parse_client_message(raw, TOOLS)
    assert request.kind == json.loads(raw)['type']
    assert json.loads(request.text) == request_json


@pytest.mark.parametrize('raw, fragment', [
    (teach(word='  '), '"word" is empty'),
    (teach(word=None), '"word" must be a string, got NoneType'),
    (teach(word=OMIT), '"word" must be a string'),
    (teach(tool='NONE'), "unknown tool 'NONE'; known tools: KNIFE, HAMMER"),  # no lesson without a tool
    (teach(tool='SPOON'), "unknown tool 'SPOON'"),
    (teach(target=[0.1, 0.2]), '"target" must be three finite numbers'),
    (teach(target=[0.1, '0.2', 0.3]), '"target" must be three finite numbers'),
    (teach(target=[0.1, True, 0.3]), '"target" must be three finite numbers'),
    (teach(target='0.1 0.2 0.3'), '"target" must be three finite numbers'),
    (teach(target=OMIT), '"target" must be three finite numbers'),
    (teach().replace('0.14', 'NaN'), '"target" must be three finite numbers'),
    (teach().replace('0.14', '1e999'), '"target" must be three finite numbers'),
    (teach().replace('0.14', '9' * 400), '"target" must be three finite numbers'),
    (teach(iterative='yes'), '"iterative" must be true or false, got str'),
    (teach(abstract=5), '"abstract" must be a string, got int'),
    (teach(word='TAP\nIT'), 'control characters'),
    (teach(undo=True), 'unexpected fields undo in this teach message'),
    ('{"type": "undo", "word": "TAP"}', 'unexpected fields word in this undo message'),
])
def test_a_malformed_teach_message_is_refused_with_a_reason(raw, fragment):
    with pytest.raises(ClientMessageError) as err:
        parse_client_message(raw, TOOLS)
    assert fragment in str(err.value)


def test_a_mailbox_keeps_only_the_latest_of_each_kind():
    async def scenario():
        box = Mailbox(max_rows=3)
        for i in range(50):
            box.put('camera', bytes([0, i]))
        box.put('status', '{"n": 1}')
        box.put_rows([[i] for i in range(10)])
        replies, latest, rows = await box.take()
        return box, latest, rows
    box, latest, rows = asyncio.run(scenario())
    assert latest == {'camera': bytes([0, 49]), 'status': '{"n": 1}'}
    assert box.dropped['camera'] == 49
    assert rows == [[7], [8], [9]]  # bounded by the plot window
    assert box.latest == {} and not box.ready.is_set()


def test_a_new_tab_gets_the_latest_state_and_the_window_and_a_gone_tab_nothing():
    async def scenario():
        hub = Hub(window_rows=2)
        hub.offer('status', 'old')
        hub.offer('status', 'new')
        hub.offer_rows([[t] for t in range(5)])
        first = hub.join()
        _, latest, rows = await first.take()
        hub.leave(first)
        hub.offer('camera', b'\x00x')
        return latest, rows, first
    latest, rows, first = asyncio.run(scenario())
    assert latest == {'status': 'new'} and rows == [[3], [4]]
    assert first.latest == {}


def test_joint_sampler_downsamples_and_holds_the_last_command():
    sampler = JointSampler(rate=10.0, window_s=1.0)
    names = list(PLOTTED_JOINTS) + ['torso_yaw']
    positions = [0.1 * i for i in range(len(names))]
    assert sampler.measure(0.0, names, positions)[10:] == [None] * 9
    assert sampler.measure(0.05, names, positions) is None  # faster than 10 Hz: skipped
    sampler.command(['r_elbow', 'neck_yaw', 'unknown'], [1.5, -0.2, 9.0])
    row = sampler.measure(0.1, names, positions)
    assert row[0] == 0.1 and row[1:10] == [round(0.1 * i, 4) for i in range(9)]
    commanded = dict(zip(PLOTTED_JOINTS, row[10:]))
    assert commanded['r_elbow'] == 1.5 and commanded['neck_yaw'] == -0.2 and commanded['r_shoulder_pitch'] is None
    assert sampler.measure(0.3, names[:3], positions[:3]) is None  # a message without the joints
    for t in range(2, 30):
        sampler.measure(t * 0.1, names, positions)
    assert len(sampler.window) == 10
    assert sampler.measure(0.5, names, positions) is not None  # a restarted clock: a new plot
    assert len(sampler.window) == 1


def test_the_outline_is_the_largest_blob_of_the_segmented_image():
    image = np.zeros((240, 320, 3), np.uint8)
    cv2.rectangle(image, (100, 50), (180, 90), (200, 30, 30), -1)
    cv2.rectangle(image, (10, 10), (14, 14), (200, 200, 200), -1)
    points = np.array(blob_outline(image))
    assert points[:, 0].min() == 100 and points[:, 0].max() == 180
    assert points[:, 1].min() == 50 and points[:, 1].max() == 90
    assert blob_outline(np.zeros((240, 320, 3), np.uint8)) == []
    dark_blue = np.zeros((240, 320, 3), np.uint8)  # any channel lit is the tool, however dark
    cv2.rectangle(dark_blue, (20, 30), (60, 70), (0, 0, 1), -1)
    points = np.array(blob_outline(dark_blue))
    assert (points.min(axis=0) == (20, 30)).all() and (points.max(axis=0) == (60, 70)).all()


OUTLINE = {'points': [[1, 2], [3, 4], [5, 6]], 'width': 320, 'height': 240}


def test_a_picture_goes_out_with_its_own_frames_outline_and_target():
    overlays = PictureOverlays(hold_s=0.4)
    overlays.hold(10.0, b'picture 10', now=0.0)
    overlays.hold(10.1, b'picture 11', now=0.1)
    overlays.target(10.1, {'x': 5.0, 'y': 6.0, 'area_px': 40})
    overlays.target(9.9, {'x': 1.0, 'y': 1.0, 'area_px': 1})  # a frame the page never got
    assert overlays.wanted(10.1) and not overlays.wanted(10.05)
    assert overlays.segmented(10.05, OUTLINE) is None  # another frame's segmentation
    picture, overlay = overlays.segmented(10.1, OUTLINE)
    assert picture == b'picture 11'
    assert overlay == {'type': 'overlay', 'known': True, **OUTLINE, 'target': {'x': 5.0, 'y': 6.0, 'area_px': 40}}
    # The older picture is dropped, not sent after its successor; nothing is left held.
    assert overlays.segmented(10.0, OUTLINE) is None and overlays.expired(now=5.0) == []


def test_a_frame_without_a_target_has_none_and_an_unanswered_one_says_so():
    overlays = PictureOverlays(hold_s=0.4)
    overlays.hold(1.0, b'a', now=0.0)
    assert overlays.segmented(1.0, OUTLINE)[1]['target'] is None  # no tool seen in that frame
    overlays.hold(2.0, b'b', now=1.0)
    overlays.hold(2.1, b'c', now=1.1)
    assert overlays.expired(now=1.3) == []  # still within hold_s
    assert overlays.expired(now=1.45) == [(b'b', {'type': 'overlay', 'known': False})]
    assert overlays.expired(now=1.6) == [(b'c', {'type': 'overlay', 'known': False})]


def test_held_pictures_are_bounded():
    overlays = PictureOverlays(hold_s=10.0, keep=3)
    for i in range(10):
        overlays.hold(float(i), bytes([i]), now=0.0)
    assert [picture for picture, _ in overlays.expired(now=11.0)] == [b'\x07', b'\x08', b'\x09']


def test_detector_words_name_colour_size_and_shape():
    view = detector_view({'status': 'tool', 'colour': 'red', 'size': 'big', 'shape': 'blade'})
    assert view['words'] == 'big red blade'
    assert detector_view({'status': 'no_tool', 'reason': 'nothing on the table'})['words'] == 'no tool'


def test_status_lines_and_the_log_drop_the_trajectory():
    assert status_line({'state': 'executing', 'step': 3, 'steps': 12}) == 'executing 3 of 12'
    assert status_line({'state': 'done', 'nearest_action': 'CHOP'}) == 'done \u2192 CHOP'
    assert status_line({'state': 'rejected', 'reason': 'empty command'}) == 'rejected: empty command'
    log = StatusLog(keep=2)
    for n in range(3):
        log.add({'state': 'done', 'command': f'C{n}', 'stamp': n, 'nearest_action': 'CHOP',
                 'executed_rad': [[0.0] * 7]})
    assert [e['command'] for e in log.view()['log']] == ['C1', 'C2']
    assert log.view()['log'][-1]['line'] == 'done \u2192 CHOP'
    assert 'executed_rad' not in log.view()['log'][0]
    accepted = log.add({'state': 'accepted', 'command': 'USE KNIFE', 'grip': 'power'})
    assert accepted['line'] == 'accepted (power grip)'   # the page shows the line as worded here


def test_trajectory_view_pairs_executed_with_the_nearest_trained():
    trained = {'CHOP': [[0.0] * 7] * 13}
    done = {'state': 'done', 'command': 'USE KNIFE', 'nearest_action': 'CHOP', 'dtw_to_nearest': 0.1,
            'executed_rad': [[0.1] * 7] * 13}
    view = trajectory_view(done, trained)
    assert view['trained'] == trained['CHOP'] and view['executed'] == done['executed_rad']
    assert trajectory_view({'state': 'executing', 'command': 'USE KNIFE'}, trained) is None


@pytest.mark.parametrize('source_hz', [10.0, 15.0, 30.0, 100.0])
def test_a_rate_gate_keeps_the_average_rate_of_a_faster_stream(source_hz):
    gate = RateGate(8.0)
    passed = [t for t in np.arange(0.0, 10.0, 1.0 / source_hz) if gate.due(float(t))]
    assert abs(len(passed) / 10.0 - 8.0) <= 0.25  # not every other frame of a 10 Hz camera (5)


def test_a_rate_gate_lets_a_slower_stream_through_and_does_not_burst_after_a_pause():
    gate = RateGate(8.0)
    assert all(gate.due(t) for t in np.arange(0.0, 2.0, 0.2))  # 5 Hz: every one
    assert gate.due(10.0) and not gate.due(10.01) and not gate.due(10.1) and gate.due(10.13)


def test_a_lesson_reads_as_one_line_with_its_progress():
    lesson = LessonView()
    seen = [lesson.view(status) for status in (
        {'state': 'demonstrating', 'word': 'TAP', 'command': 'TAP HAMMER', 'abstract': 'MAKE', 'step': 0, 'steps': 12},
        {'state': 'demonstrating', 'word': 'TAP', 'step': 4, 'steps': 12},  # no command: the first one's
        {'state': 'learning', 'word': 'TAP', 'epochs': 350, 'max_epochs': 10000, 'eta_s': 2.7},
        {'state': 'taught', 'word': 'TAP', 'command': 'TAP HAMMER', 'abstract': 'MAKE', 'epochs': 900,
         'converged': True, 'mse': 0.001, 'learn_s': 3.1, 'model': '34e75400e6d3'},
        {'state': 'undone', 'word': 'undo', 'taught': [], 'model': '0123456789ab'},
        {'state': 'refused', 'word': 'TAP', 'reason': 'HAMMER is not in view'},
        {'state': 'failed', 'word': 'TAP', 'reason': 'RuntimeError: out of memory'},
    )]
    assert [view['line'] for view in seen] == [
        'demonstrating TAP HAMMER: step 0 of 12',
        'demonstrating TAP HAMMER: step 4 of 12',
        'learning 350 of at most 10000 epochs (about 3 s left)',
        'taught TAP HAMMER (model 34e75400e6d3)',
        'undone the last lesson (taught words: none; model 0123456789ab)',
        'refused: HAMMER is not in view',
        'failed: RuntimeError: out of memory',
    ]
    assert [view['progress'] for view in seen[:3]] == [
        {'value': 0, 'max': 12}, {'value': 4, 'max': 12}, {'value': 350, 'max': 10000}]
    assert all(view['progress'] is None for view in seen[3:])
    assert seen[0]['type'] == 'lesson' and seen[3]['state'] == 'taught'


@pytest.mark.parametrize('status', [
    {'state': 'demonstrating', 'word': 'TAP', 'step': 'four', 'steps': 12},
    {'state': 'demonstrating', 'word': 'TAP', 'step': 4, 'steps': 0},
    {'state': 'learning', 'word': 'TAP', 'epochs': 10 ** 400, 'max_epochs': True, 'eta_s': 'soon'},
    {'state': 'learning', 'word': None},
    {'word': ['odd'], 'command': 7},
])
def test_an_odd_teaching_status_still_reads_as_a_line_without_progress(status):
    view = LessonView().view(status)
    assert isinstance(view['line'], str) and view['progress'] is None
    json.dumps(view)  # what the page gets


def test_a_step_of_another_lesson_is_not_named_by_the_last_ones_command():
    lesson = LessonView()
    lesson.view({'state': 'taught', 'word': 'TAP', 'command': 'TAP HAMMER', 'model': 'x'})
    assert lesson.view({'state': 'demonstrating', 'word': 'POKE', 'step': 1, 'steps': 12})['line'] == \
        'demonstrating POKE: step 1 of 12'
