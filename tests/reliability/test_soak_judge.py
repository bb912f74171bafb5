"""The soak's verdict on one command (icub_tools.soak.judge), without a graph."""
from icub_tools.soak import SETTLE_S, judge, steadiest_tool_s


def status(state, **fields):
    return {'state': state, 'command': 'x', **fields}


def test_a_valid_command_done_as_its_action_is_done_and_as_another_is_wrong():
    assert judge('valid', 'CHOP', [status('accepted'), status('done', nearest_action='CHOP')]) == 'done'
    assert judge('valid', 'CHOP', [status('accepted'), status('done', nearest_action='SLICE')]) == 'wrong'


def test_a_refusal_of_a_tool_the_detector_never_held_steadily_is_unseen():
    refused = [status('rejected', reason='tool not yet recognised: the scene changed and ...')]
    # the soak of 14 Dec: a tool described for 0.87 s, then under the hand for 8.6 s
    glimpsed = steadiest_tool_s([(0.0, 'at_border'), (0.06, 'touches_arm'), (0.52, 'tool'),
                                 (1.39, 'touches_arm')], placed_at=0.0, answered_at=10.0)
    assert 0.86 < glimpsed < 0.88 and judge('valid', 'HIT', refused, glimpsed) == 'unseen'
    out_of_view = [status('rejected', reason='no tool in view: the object detector reports no features')]
    gone = steadiest_tool_s([(-5.0, 'tool'), (0.3, 'no_tool')], placed_at=0.0, answered_at=1.2)
    assert gone == 0.3 and judge('valid', 'CHOP', out_of_view, gone) == 'unseen'


def test_a_refusal_while_the_detector_held_a_tool_steadily_is_wrong():
    refused = [status('rejected', reason='tool not yet recognised: the scene changed and ...')]
    held = steadiest_tool_s([(-1.0, 'no_tool'), (0.5, 'tool')], placed_at=0.0, answered_at=10.0)
    assert held == 9.5 and judge('valid', 'HIT', refused, held) == 'wrong'
    # nothing new from the detector: the tool in force at the placement still stands
    stale = steadiest_tool_s([(-3.0, 'tool')], placed_at=0.0, answered_at=10.0)
    assert stale == 10.0 and judge('valid', 'HIT', refused, stale) == 'wrong'
    assert judge('valid', 'HIT', refused, None) == 'wrong'  # nothing known of the detector
    # a span counts from the placement, and only up to the answer
    assert steadiest_tool_s([(-3.0, 'tool'), (0.4, 'at_border')], 0.0, 10.0) == 0.4
    assert judge('valid', 'HIT', refused, SETTLE_S) == 'wrong'


def test_other_refusals_of_a_valid_command_are_wrong_and_invalid_ones_are_rejected():
    busy = [status('rejected', reason='busy: executing "USE KNIFE"')]
    assert judge('valid', 'CHOP', busy, 0.0) == 'wrong'
    assert judge('invalid', None, [status('rejected', reason='empty command')]) == 'rejected'
    assert judge('invalid', None, [status('accepted'), status('done', nearest_action='CHOP')]) == 'wrong'
    assert judge('valid', 'CHOP', []) == 'unanswered'
    assert judge('valid', 'CHOP', [status('accepted'), status('aborted', reason='no joint states')]) == 'aborted'
