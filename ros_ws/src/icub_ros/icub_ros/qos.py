"""The QoS profiles of the graph, REP-2003 style, declared once.

Drivers publish their sensor streams reliable (the system default), so that reliable and
best-effort subscribers can both connect; subscribers of sensor streams use the sensor-data
profile (best effort, shallow), so a slow reader never holds the driver back.
"""
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

# Publisher side of a sensor stream (joint states, camera, segmentation, target).
SENSOR_PUBLISHER = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                              history=HistoryPolicy.KEEP_LAST)
# The joint states' publisher keeps a second of them (100 at 100 Hz), not 10: a reliable
# reader (the recorder, a counter) that stalls for more than 0.1 s would otherwise lose the
# states the writer overwrote before they were acknowledged (the recorder lost 13 of 585 in a
# CI run while a best-effort test subscriber heard all 585). Publishing never waits on it.
JOINT_STATE_PUBLISHER = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                                   history=HistoryPolicy.KEEP_LAST)
# Subscriber side of a sensor stream.
SENSOR_SUBSCRIBER = qos_profile_sensor_data
# Commands and words: every message matters, none is replayed to a late joiner.
COMMAND = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
# The latest value only, also for a late joiner (the detector's features).
LATEST = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.TRANSIENT_LOCAL)
# Status streams: the recent history, replayed to a late joiner.
STATUS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.TRANSIENT_LOCAL)
# The network's command reader: reliable and keep-all, so a full queue holds the writer back
# rather than dropping; a flood is answered or counted by the runner's policy
# (grounding_net.runner), not lost unseen in a short DDS queue.
COMMAND_QUEUE = QoSProfile(depth=1, history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
# A client's reader of the statuses (icub_graph.client): deep enough that a flood of answers
# is not lost in its own queue, and the recent history replayed to it as it joins.
STATUS_READER = QoSProfile(depth=20000, reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL)
# A benchmark's reader of the joint states: reliable and deeply queued, so a busy moment in
# the benchmark's process loses none of the 100 Hz stream it counts.
JOINT_STATE_COUNTER = QoSProfile(depth=500, reliability=ReliabilityPolicy.RELIABLE)
