"""teleop_node (`biped teleop`): drive the robot from the keyboard on /cmd_vel and /gait_cmd.

The shell over biped_bringup.teleop: reads single keys from the terminal (cbreak mode, restored on exit),
publishes what the core returns, repeats the current /cmd_vel every repeat_period s of wall time once a
key has set it (mpc_node drops a command silent for cmd_timeout s), and publishes a stop on exit.
The limits shown and clamped to are mpc_node's, read from its params files (config/mpc_node.yaml).
Without a terminal on stdin it exits 2 at once, before touching ROS.
"""

from __future__ import annotations

import argparse
import os
import select
import sys
from collections.abc import Sequence

NOT_A_TTY = "biped teleop: needs an interactive terminal on stdin (it reads single key presses)."


def main(argv: Sequence[str] | None = None) -> int:
    argparse.ArgumentParser(prog="biped teleop", description=__doc__.split("\n\n")[0]).parse_args(argv)
    if not os.isatty(sys.stdin.fileno()):
        print(NOT_A_TTY, file=sys.stderr)
        return 2
    import termios
    import tty

    import rclpy
    from geometry_msgs.msg import Twist
    from rclpy.duration import Duration
    from rclpy.executors import ExternalShutdownException
    from rclpy.node import Node
    from rclpy.signals import SignalHandlerOptions
    from std_msgs.msg import String

    from biped_bringup.config_files import node_config
    from biped_bringup.teleop import Teleop, TeleopConfig, help_text

    class TeleopNode(Node):
        """The publishers, and TeleopConfig's parameters (step sizes, repeat period)."""

        def __init__(self) -> None:
            super().__init__("teleop_node")
            self.cfg = declare_config(self, TeleopConfig)

    from biped_ros.params import declare_config

    # no rclpy signal handler: Ctrl-C is a KeyboardInterrupt here and the context stays up for the stop
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = TeleopNode()
    core = Teleop(limits=node_config("mpc_node").command, config=node.cfg)
    pub_cmd = node.create_publisher(Twist, "/cmd_vel", 10)
    pub_gait = node.create_publisher(String, "/gait_cmd", 10)

    def publish_twist(v: tuple[float, float, float]) -> None:
        msg = Twist()
        msg.linear.x, msg.linear.y, msg.angular.z = v
        pub_cmd.publish(msg)

    fd = sys.stdin.fileno()
    saved = termios.tcgetattr(fd)
    driving = False  # a twist key was pressed: repeat the command from then on
    print(help_text(core), flush=True)
    try:
        tty.setcbreak(fd)
        while rclpy.ok():
            ready, _, _ = select.select([fd], [], [], core.config.repeat_period)
            if not ready:
                if driving:
                    publish_twist(core.twist())
                continue
            key = os.read(fd, 1).decode(errors="replace")
            if not key:  # end of input
                break
            act = core.press(key)
            if act.quit:
                break
            if act.twist is not None:
                publish_twist(act.twist)
                driving = True
            if act.gait is not None:
                msg = String()
                msg.data = act.gait
                pub_gait.publish(msg)
            print(act.note, flush=True)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        termios.tcsetattr(fd, termios.TCSADRAIN, saved)
        if rclpy.ok():
            publish_twist((0.0, 0.0, 0.0))  # stop on exit, as teleop_twist_keyboard does
            pub_cmd.wait_for_all_acked(Duration(seconds=1.0))  # delivered before the process ends
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
