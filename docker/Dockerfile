# deltanav on a full ROS 2 Jazzy install: the official ros:jazzy-ros-base image (Ubuntu 24.04 "noble",
# Python 3.12; it already has colcon, rosdep, launch/launch_ros, rosbag2 and Fast DDS).
#
# Build from the repository root (the context must be the root: it copies ros2_ws/src):
#   docker build -f docker/Dockerfile -t deltanav:jazzy .
#   docker build -f docker/Dockerfile --build-arg TORCH_INDEX_URL=<PyTorch's CPU wheel index> -t deltanav:jazzy .
# Run (host network so the MAVLink/DDS traffic of several containers and machines meets):
#   docker run --rm -it --network host --ipc host deltanav:jazzy                      # ros2 launch ... fly
#   docker run --rm -it --network host --ipc host deltanav:jazzy ros2 launch uav_bringup train.launch.py sims:=4
#   docker run --rm -it --network host --ipc host deltanav:jazzy python3 -m uav_bringup.supervisor up fly
# See docker/compose.yaml for a fly service and a training setup spread over several containers.
# Not built in CI: no Docker engine runs on the CI machines (tests/test_docker_files.py checks this file).
FROM ros:jazzy-ros-base

# 1: install the distribution's mavros_msgs (ros-jazzy-mavros-msgs, the real MAVROS interfaces, with the
#    geographic_msgs they use) and skip our wire-compatible copies of both;
# 0: build our ros2_ws/src/mavros_msgs and geographic_msgs instead (no extra apt package).
# ros-base has the real tf2_msgs, so our wire-compatible copy of it is never built here.
ARG REAL_MAVROS_MSGS=1
# torch: the version of tools/requirements.txt. The default index's Linux x86_64 torch wheel is the CUDA
# build (it runs on CPU too, but is some GB larger); pass PyTorch's CPU-only wheel index as TORCH_INDEX_URL
# to get the CPU build (torch==2.13.0+cpu, as in the host venv).
ARG TORCH_VERSION=2.13.0
ARG TORCH_INDEX_URL=

SHELL ["/bin/bash", "-o", "pipefail", "-c"]
ENV DEBIAN_FRONTEND=noninteractive \
    PIP_BREAK_SYSTEM_PACKAGES=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    PYTHONUNBUFFERED=1 \
    RMW_IMPLEMENTATION=rmw_fastrtps_cpp

# System packages: pip, a compiler for pybullet's sdist, the mcap storage plugin of rosbag2 (deltanav's bags
# are mcap by default), and the interface build tools (ament_cmake + rosidl come with ros-base).
RUN apt-get update \
 && apt-get install -y --no-install-recommends \
      build-essential python3-dev python3-pip python3-colcon-common-extensions \
      ros-jazzy-rmw-fastrtps-cpp ros-jazzy-rosbag2-storage-mcap ros-jazzy-launch-ros \
      ros-jazzy-sensor-msgs ros-jazzy-nav-msgs ros-jazzy-geometry-msgs ros-jazzy-std-srvs \
      ros-jazzy-rosgraph-msgs ros-jazzy-rosidl-default-generators \
 && if [ "$REAL_MAVROS_MSGS" = 1 ]; then apt-get install -y --no-install-recommends ros-jazzy-mavros-msgs; fi \
 && rm -rf /var/lib/apt/lists/*

# Python packages (into the system Python 3.12; PEP 668's guard is lifted by PIP_BREAK_SYSTEM_PACKAGES).
COPY docker/requirements.txt /tmp/deltanav-requirements.txt
RUN python3 -m pip install ${TORCH_INDEX_URL:+--extra-index-url "$TORCH_INDEX_URL"} "torch==${TORCH_VERSION}" \
 && python3 -m pip install -r /tmp/deltanav-requirements.txt \
 && python3 -c "import torch, pybullet, pymavlink, gymnasium, safetensors, rosbags, numpy; print('torch', torch.__version__, 'numpy', numpy.__version__)"

# The workspace, built with colcon (no symlinks: the image is self-contained).
WORKDIR /opt/deltanav
COPY ros2_ws/src ros2_ws/src
COPY docker/entrypoint.sh /opt/deltanav/entrypoint.sh
RUN source /opt/ros/jazzy/setup.bash \
 && cd ros2_ws \
 && skip=(--packages-skip tf2_msgs) \
 && if [ "$REAL_MAVROS_MSGS" = 1 ]; then skip=(--packages-skip tf2_msgs mavros_msgs geographic_msgs); fi \
 && colcon build "${skip[@]}" --cmake-args -DBUILD_TESTING=OFF \
 && rm -rf build log \
 && chmod +x /opt/deltanav/entrypoint.sh

# Runs (logs, bags, metrics) go to /work/runs: mount a volume there.
WORKDIR /work
ENTRYPOINT ["/opt/deltanav/entrypoint.sh"]
CMD ["ros2", "launch", "uav_bringup", "fly.launch.py"]
