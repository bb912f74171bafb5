"""The graph's Fast DDS profile: chosen unless the user chose, and really applied by this rmw."""
from __future__ import annotations

import os
import subprocess
import sys

from rosgraph import ROOT

from icub_ros.transport import PROFILE_VARIABLE, RANGE_VARIABLE, graph_profile, use_graph_profile

SEGMENT_BYTES = 8 * 1024 * 1024
# A participant made, then the sizes of the shared-memory files its process maps.
PROBE = """
import rclpy, time
rclpy.init()
node = rclpy.create_node('transport_probe')
time.sleep(1.0)
sizes = set()
for line in open('/proc/self/maps'):
    fields = line.split()
    if len(fields) > 5 and fields[5].startswith('/dev/shm/fastrtps_') and 'port' not in fields[5]:
        start, end = (int(x, 16) for x in fields[0].split('-'))
        sizes.add(end - start)
print(max(sizes, default=0))
"""


def test_the_graph_profile_is_chosen_under_localhost_unless_the_user_named_one():
    environ = {RANGE_VARIABLE: 'LOCALHOST'}
    chosen = use_graph_profile(environ)
    assert environ[PROFILE_VARIABLE] == chosen and chosen.endswith('config/fastdds.xml')
    assert os.path.exists(chosen)
    mine = {RANGE_VARIABLE: 'LOCALHOST', PROFILE_VARIABLE: '/home/me/my_profile.xml'}
    assert use_graph_profile(mine) == '/home/me/my_profile.xml' and mine[PROFILE_VARIABLE] == '/home/me/my_profile.xml'
    none = {RANGE_VARIABLE: 'LOCALHOST', PROFILE_VARIABLE: ''}  # an empty name is a choice too: no profile
    assert use_graph_profile(none) == ''


def test_off_localhost_the_users_transports_stand():
    """Under SUBNET (the two-host test picks UDP alone) the graph's shared memory is not added,
    and a process that inherited the profile from scripts/env.sh drops it; a user's own stays."""
    for environ in ({}, {RANGE_VARIABLE: 'SUBNET'}, {RANGE_VARIABLE: 'SUBNET', PROFILE_VARIABLE: graph_profile()}):
        assert use_graph_profile(environ) == '' and PROFILE_VARIABLE not in environ, environ
    mine = {RANGE_VARIABLE: 'SUBNET', PROFILE_VARIABLE: '/home/me/my_profile.xml'}
    assert use_graph_profile(mine) == '/home/me/my_profile.xml'


def largest_segment(profile: str | None) -> int:
    env = {k: v for k, v in os.environ.items() if k != PROFILE_VARIABLE}
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'  # as the scripts run it
    if profile is not None:
        env[PROFILE_VARIABLE] = profile
    done = subprocess.run([sys.executable, '-c', PROBE], env=env, capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    return int(done.stdout.split()[-1])


def test_under_localhost_discovery_a_participant_gets_the_profile_segment():
    """rmw_fastrtps adds its own shared memory under LOCALHOST; the profile's must still be there
    (an rmw that dropped it would bring back the 512 KiB segment, and the stuck camera)."""
    with_profile = largest_segment(str(ROOT / 'config' / 'fastdds.xml'))
    without = largest_segment('')
    assert with_profile >= SEGMENT_BYTES, with_profile
    assert without < 1024 * 1024, without  # Fast DDS's own: 512 KiB and its bookkeeping
