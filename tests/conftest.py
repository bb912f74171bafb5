"""Session-wide test setup: a ROS 2 graph of our own that stays on this machine.

The domain id is chosen before rclpy is imported anywhere, from the test run's PID, so two
runs on one machine (or a run beside a user's graph) never hear each other.
"""
import os

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
if 'ICUB_TEST_DOMAIN_ID' not in os.environ:
    # 1..200: valid for Fast DDS, away from the default domain 0 a user's graph sits on.
    os.environ['ICUB_TEST_DOMAIN_ID'] = str(1 + os.getpid() % 200)
os.environ['ROS_DOMAIN_ID'] = os.environ['ICUB_TEST_DOMAIN_ID']

import pytest  # noqa: E402


@pytest.fixture(scope='session')
def ros_env():
    """Environment for node subprocesses: the same domain, localhost discovery."""
    env = dict(os.environ)
    env['PYTHONUNBUFFERED'] = '1'
    return env


@pytest.fixture(scope='session')
def ros_context():
    import rclpy
    rclpy.init()
    yield rclpy
    rclpy.try_shutdown()


@pytest.fixture
def graph(ros_context):
    """A test-side node spinning in a background thread (see rosgraph.GraphClient)."""
    from rosgraph import GraphClient
    client = GraphClient()
    yield client
    client.close()
