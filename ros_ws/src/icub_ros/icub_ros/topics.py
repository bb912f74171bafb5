"""The graph's topics, one list for the nodes, the harness's client and the recorder
(docs/architecture.md's contract). Pure: names and message types only.

The names are relative, so they follow a namespace (`__ns:=/robot1` moves the whole graph);
/clock is global, as ROS's clock topic is. GRAPH_TOPICS gives each its message type under its
name in the root namespace.
"""
from __future__ import annotations

CLOCK = '/clock'
JOINT_STATES = 'icub/joint_states'
ARM_COMMAND = 'icub/right_arm/command'
HEAD_COMMAND = 'icub/head/command'
IMAGE = 'icub/camera/image_raw'
CAMERA_INFO = 'icub/camera/camera_info'
GRASP = 'icub/right_hand/grasp'
PLACE = 'sim/object'
FEATURES = 'object_detector/features'
TARGET = 'object_detector/target'
SEGMENTED = 'object_detector/segmented'
DETECTOR_STATUS = 'object_detector/status'
COMMAND = 'grounding/command'
WORDS = 'grounding/words'
STATUS = 'grounding/status'
# The teaching node's (word_teacher, started by run_graph.sh --teach): not in GRAPH_TOPICS,
# which holds the topics every graph has.
TEACH = 'grounding/teach'          # std_msgs/String: a teach request (JSON, word_teacher.request)
TEACHING = 'grounding/teaching'    # std_msgs/String: the lesson's progress and outcome (JSON)
TEACH_TRAJECTORY = 'grounding/teach/trajectory'   # trajectory_msgs/JointTrajectory: a demonstration

_TYPES = {
    CLOCK: 'rosgraph_msgs/msg/Clock',
    JOINT_STATES: 'sensor_msgs/msg/JointState',
    ARM_COMMAND: 'sensor_msgs/msg/JointState',
    HEAD_COMMAND: 'sensor_msgs/msg/JointState',
    IMAGE: 'sensor_msgs/msg/Image',
    CAMERA_INFO: 'sensor_msgs/msg/CameraInfo',
    GRASP: 'std_msgs/msg/String',
    PLACE: 'std_msgs/msg/String',
    FEATURES: 'std_msgs/msg/Float32MultiArray',
    TARGET: 'geometry_msgs/msg/PointStamped',
    SEGMENTED: 'sensor_msgs/msg/Image',
    DETECTOR_STATUS: 'std_msgs/msg/String',
    COMMAND: 'std_msgs/msg/String',
    WORDS: 'std_msgs/msg/String',
    STATUS: 'std_msgs/msg/String',
}
# topic -> message type, as published in the graph in the root namespace.
GRAPH_TOPICS = {name if name.startswith('/') else f'/{name}': kind for name, kind in _TYPES.items()}


def graph_topics(namespace: str = '') -> dict[str, str]:
    """The graph's topics when it runs in `namespace` (`__ns:=/robot1`): every name moves
    with it but /clock, which is global as ROS's clock topic is."""
    prefix = namespace.rstrip('/')
    if prefix and not prefix.startswith('/'):
        raise ValueError(f'a namespace is absolute (/robot1), got {namespace!r}')
    return {(topic if topic == CLOCK else prefix + topic): kind for topic, kind in GRAPH_TOPICS.items()}


def contract_name(topic: str, namespace: str = '') -> str:
    """'/robot1/grounding/status' in namespace '/robot1' -> '/grounding/status'."""
    prefix = namespace.rstrip('/')
    return topic[len(prefix):] if prefix and topic.startswith(prefix + '/') else topic
