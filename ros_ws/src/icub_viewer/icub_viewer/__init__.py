"""icub_viewer: a live page in the browser showing what the robot sees and does.

The node (node.py) subscribes to the graph's streams and hands them, already encoded, to an
aiohttp server (server.py) running its own event loop in its own thread; per-client
mailboxes (hub.py) keep only the latest of each kind, so a slow tab loses frames instead of
queueing them. What a tab may send is checked in protocol.py; views.py turns messages into
what the page draws. Only node.py imports rclpy.
"""
