"""A publisher of the bridge's two streams at the bridge's sizes and rates, nothing else:
13-joint JointState at 100 Hz and a 320x240 rgb8 Image (230 KB) on every 7th of them, from one
timer, with the graph's QoS. Run as a process by test_shared_memory.py: the bridge's own timing
brought the stuck camera about less often than this plain one (docs/architecture.md)."""
import rclpy
from rclpy.node import Node
from sensor_msgs.msg import Image, JointState

from icub_ros import qos
from icub_ros.transport import use_graph_profile

JOINTS = [f'joint_{i:02d}' for i in range(13)]
WIDTH, HEIGHT = 320, 240


def main():
    use_graph_profile()
    rclpy.init()
    node = Node('stream_publisher')
    joints = node.create_publisher(JointState, 'icub/joint_states', qos.JOINT_STATE_PUBLISHER)
    camera = node.create_publisher(Image, 'icub/camera/image_raw', qos.SENSOR_PUBLISHER)
    frame = Image(height=HEIGHT, width=WIDTH, encoding='rgb8', step=3 * WIDTH, data=bytes(3 * WIDTH * HEIGHT))
    ticks = [0]

    def tick():
        ticks[0] += 1
        state = JointState(name=JOINTS, position=[0.0] * 13, velocity=[0.0] * 13, effort=[0.0] * 13)
        state.header.stamp = node.get_clock().now().to_msg()
        joints.publish(state)
        if ticks[0] % 7 == 0:
            frame.header.stamp = state.header.stamp
            camera.publish(frame)
    node.create_timer(0.01, tick)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    rclpy.try_shutdown()


if __name__ == '__main__':
    main()
