"""The soak's verdict on one command (grounding_net.soak.judge), without a graph."""
from grounding_net.soak import judge


def status(state, **fields):
    return {'state': state, 'command': 'x', **fields}


def test_a_valid_command_done_as_its_action_is_done_and_as_another_is_wrong():
    assert judge('valid', 'CHOP', [status('accepted'), status('done', nearest_action='CHOP')]) == 'done'
    assert judge('valid', 'CHOP', [status('accepted'), status('done', nearest_action='SLICE')]) == 'wrong'


def test_a_refusal_of_a_tool_the_detector_never_saw_is_unseen():
    refused = [status('rejected', reason='tool not yet recognised: the scene changed and ...')]
    assert judge('valid', 'HIT', refused, ['tool', 'at_border', 'touches_arm']) == 'unseen'
    out_of_view = [status('rejected', reason='no tool in view: the object detector reports no features')]
    assert judge('valid', 'CHOP', out_of_view, ['tool', 'no_tool']) == 'unseen'


def test_a_refusal_while_the_detector_reported_a_tool_is_wrong():
    refused = [status('rejected', reason='tool not yet recognised: the scene changed and ...')]
    assert judge('valid', 'HIT', refused, ['no_tool', 'tool']) == 'wrong'
    # nothing new from the detector: the tool in force at the placement still stands
    assert judge('valid', 'HIT', refused, ['tool']) == 'wrong'
    assert judge('valid', 'HIT', refused, []) == 'wrong'


def test_other_refusals_of_a_valid_command_are_wrong_and_invalid_ones_are_rejected():
    busy = [status('rejected', reason='busy: executing "USE KNIFE"')]
    assert judge('valid', 'CHOP', busy, ['no_tool']) == 'wrong'
    assert judge('invalid', None, [status('rejected', reason='empty command')]) == 'rejected'
    assert judge('invalid', None, [status('accepted'), status('done', nearest_action='CHOP')]) == 'wrong'
    assert judge('valid', 'CHOP', []) == 'unanswered'
    assert judge('valid', 'CHOP', [status('accepted'), status('aborted', reason='no joint states')]) == 'aborted'
