"""grounding_net refuses to start, with a clear line, on a missing or broken checkpoint."""
import pytest
from rosgraph import NodeProcess, wait_for

pytestmark = pytest.mark.graph


@pytest.mark.parametrize('make, expected', [
    (lambda tmp: tmp / 'absent.pt', 'does not exist'),
    (lambda tmp: (tmp / 'corrupt.pt').write_bytes(b'not a checkpoint') and tmp / 'corrupt.pt', 'corrupt'),
], ids=['missing', 'corrupt'])
def test_bad_checkpoint_stops_the_node_with_a_clear_message(ros_env, tmp_path, make, expected):
    path = make(tmp_path)
    node = NodeProcess('grounding_net', ros_env, ['--ros-args', '-p', f'checkpoint:={path}'], tmp_path)
    assert wait_for(lambda: not node.alive(), 60), 'the node kept running'
    assert node.stop() == 2
    log = node.log()
    assert 'cannot start' in log and str(path) in log and expected in log, log
