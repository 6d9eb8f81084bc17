"""The shell layer every node uses: the lean spin loop, QoS profiles, publishers and subscriptions, ROS
parameters declared from config dataclasses, diagnostics. May import rclpy; the cores never import it."""
