"""yarp_control_msgs as built here against the driver's published table (yarp-devices-ros2 v2.0.0):
every field, type and default of the messages and services the adapter uses, the ROS type names
(Fast DDS derives its type names from them: yarp_control_msgs::msg::dds_::Position_), and the
topic and service names under the driver's msgs_name. Pure: no graph."""
import math

import pytest
from rosgraph import ROOT
from rosidl_adapter.parser import parse_message_file, parse_service_file

from icub_real_adapter import adapter

SOURCE = ROOT / 'ros_ws' / 'interfaces' / 'yarp_control_msgs'
REPLY = [('string', 'response', 'NOT_SPECIFIED'), ('string', 'opt_descr', None)]
# name -> (request or message fields, response fields); (type, name, default)
TABLE = {
    'msg/Position': ([('string[]', 'names', None), ('double[]', 'positions', None),
                      ('double[]', 'ref_velocities', None)], None),
    'msg/PositionDirect': ([('string[]', 'names', None), ('double[]', 'positions', None)], None),
    'msg/Velocity': ([('string[]', 'names', None), ('double[]', 'velocities', None),
                      ('double[]', 'ref_accelerations', None)], None),
    'srv/GetJointsNames': ([('sequence<int32>', 'joint_indexes', None)], [('string[]', 'names', None)] + REPLY),
    'srv/GetControlModes': ([('string[]', 'names', None)], [('string[]', 'modes', None)] + REPLY),
    'srv/SetControlModes': ([('string[]', 'names', None), ('string[]', 'modes', None)], REPLY),
    'srv/GetAvailableControlModes': ([('boolean', 'only_implemented', None)], [('string[]', 'modes', None)] + REPLY),
    'srv/GetPosition': ([('string[]', 'names', None)], [('double[]', 'positions', None)] + REPLY),
    'srv/GetVelocity': ([('string[]', 'names', None)], [('double[]', 'velocities', None)] + REPLY),
}
# The .msg spelling of the same types.
SPELLING = {'string[]': 'string[]', 'double[]': 'float64[]', 'sequence<int32>': 'int32[]', 'boolean': 'bool',
            'string': 'string'}


def built(kind_name):
    import importlib
    kind, name = kind_name.split('/')
    return getattr(importlib.import_module(f'yarp_control_msgs.{kind}'), name)


def generated_fields(cls):
    """[(type, name, default)] of a generated class, its defaults read from a fresh instance."""
    instance = cls()
    types = cls.get_fields_and_field_types()
    out = []
    for name, kind in types.items():
        value = getattr(instance, name)
        default = value if isinstance(value, str) and value else None
        out.append((kind.replace('sequence<string>', 'string[]').replace('sequence<double>', 'double[]'), name,
                    default))
    return out


@pytest.mark.parametrize('kind_name', sorted(TABLE))
def test_the_built_package_has_every_field_and_default_of_the_table(kind_name):
    request, response = TABLE[kind_name]
    cls = built(kind_name)
    if response is None:
        assert generated_fields(cls) == request
    else:
        assert generated_fields(cls.Request) == request
        assert generated_fields(cls.Response) == response


@pytest.mark.parametrize('kind_name', sorted(TABLE))
def test_the_source_files_say_the_table_and_nothing_else(kind_name):
    request, response = TABLE[kind_name]
    path = SOURCE / f'{kind_name}.{kind_name.split("/")[0]}'
    spelled = lambda fields: [(SPELLING[t], n, d) for t, n, d in fields]  # noqa: E731
    as_parsed = lambda spec: [(str(f.type), f.name, f.default_value) for f in spec.fields]  # noqa: E731
    if response is None:
        assert as_parsed(parse_message_file('yarp_control_msgs', str(path))) == spelled(request)
    else:
        spec = parse_service_file('yarp_control_msgs', str(path))
        assert as_parsed(spec.request) == spelled(request)
        assert as_parsed(spec.response) == spelled(response)


def test_the_type_names_on_the_graph_are_the_drivers(ros_context):
    """What the graph reports for a writer and a server of each type: the driver's type names."""
    from rclpy.node import Node
    from rosgraph import wait_for
    node = Node('yarp_control_msgs_contract')
    try:
        for kind_name in TABLE:
            kind, name = kind_name.split('/')
            topic = f'/contract/{name.lower()}'
            if kind == 'msg':
                node.create_publisher(built(kind_name), topic, 1)
            else:
                node.create_service(built(kind_name), topic, lambda request, response: response)
        wanted = {(f'/contract/{k.split("/")[1].lower()}', f'yarp_control_msgs/{k}') for k in TABLE}
        seen = lambda: {(n, t) for n, types in node.get_topic_names_and_types()  # noqa: E731
                        + node.get_service_names_and_types() for t in types}
        assert wait_for(lambda: wanted <= seen(), 10), sorted(wanted - seen())
    finally:
        node.destroy_node()


def test_a_message_round_trips_through_the_c_type_support():
    from rclpy.serialization import deserialize_message, serialize_message
    position = built('msg/Position')(names=['r_elbow'], positions=[1.25], ref_velocities=[0.5])
    back = deserialize_message(serialize_message(position), built('msg/Position'))
    assert list(back.names) == ['r_elbow'] and list(back.positions) == [1.25] and list(back.ref_velocities) == [0.5]
    assert math.isnan(deserialize_message(serialize_message(built('msg/PositionDirect')(
        names=['r_elbow'], positions=[math.nan])), built('msg/PositionDirect')).positions[0])


def test_the_adapter_uses_the_drivers_topic_and_service_names():
    assert (adapter.POSITION_TOPIC, adapter.DIRECT_TOPIC, adapter.VELOCITY_TOPIC) == (
        'position', 'position_direct', 'velocity')
    assert set(adapter.SERVICES) == {'get_joints_names', 'get_modes', 'set_modes', 'get_position',
                                     'get_velocity', 'get_available_modes'}
    assert adapter.MODES == ('POSITION', 'POSITION_DIRECT') and adapter.OK == 'OK'
