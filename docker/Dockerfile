# A native ROS 2 Jazzy image of this workspace, for users who want `ros2 run`, `ros2 launch` and
# `ros2 bag record` (which the PyPI wheels used by `make setup` do not provide).
# NOT exercised by CI (no Docker engine on the project's machines); see docker/README.md.
#
#   docker build -f docker/Dockerfile -t biped-mpc .          # from the repository root
#   docker run --rm -it biped-mpc ros2 run biped_sim sim_node --ros-args \
#       --params-file /ws/src/biped_bringup/config/sim_node.yaml
FROM ros:jazzy-ros-base

ENV DEBIAN_FRONTEND=noninteractive \
    MUJOCO_GL=egl \
    PIP_BREAK_SYSTEM_PACKAGES=1

# Debian/Ubuntu packages: pip, the rosidl build tools, rosbag2 (`ros2 bag record`) with its MCAP/sqlite storage,
# EGL for headless MuJoCo rendering; numpy (1.26.4), scipy (1.11.4), yaml, matplotlib from apt (matching the
# image's Python), and pinocchio from the ROS apt repository (ros-jazzy-pinocchio 4.1.0, Python bindings built
# against that numpy 1.x: the PyPI wheel pin==4.1.0 needs numpy >= 2, which breaks the apt message packages).
RUN apt-get update && apt-get install -y --no-install-recommends \
        python3-pip python3-colcon-common-extensions python3-numpy python3-scipy python3-yaml \
        python3-matplotlib python3-pytest \
        ros-jazzy-rosidl-default-generators ros-jazzy-rosbag2 ros-jazzy-rosbag2-storage-mcap \
        ros-jazzy-launch-ros ros-jazzy-ros2launch ros-jazzy-pinocchio \
        libegl1 libgl1 libglvnd0 \
    && rm -rf /var/lib/apt/lists/*

# What apt does not have: the same versions as requirements.txt (the system Python of ros:jazzy is 3.12).
# numpy and scipy stay at the apt versions (pinned here so pip never replaces them): the apt message packages
# and pinocchio are C extensions built against numpy 1.26. Every pin below accepts numpy 1.26.4 and scipy
# 1.11.4 (checked with `pip install --dry-run`, see docker/README.md).
RUN pip3 install --no-cache-dir --break-system-packages \
        mujoco==4.0.1 osqp==1.1.3 rosbags==0.11.9 qpsolvers==4.13.0 daqp==0.11.0 \
        clarabel==0.11.1 quadprog==0.1.14 imageio-ffmpeg==0.8.2 pydantic==2.14.3 \
        numpy==1.26.4 scipy==1.11.4

# The same package sources, built the same way as `make setup` (colcon, no tests)
WORKDIR /ws
COPY src/ /ws/src/
RUN . /opt/ros/jazzy/setup.sh \
    && colcon build --cmake-args -DBUILD_TESTING=OFF

# every shell and `docker run` command gets ROS + the workspace
RUN printf '%s\n' '. /opt/ros/jazzy/setup.sh' '. /ws/install/setup.sh' > /ws/env.sh \
    && echo '. /ws/env.sh' >> /etc/bash.bashrc
ENTRYPOINT ["/bin/bash", "-c", ". /ws/env.sh && exec \"$@\"", "--"]
CMD ["bash"]
