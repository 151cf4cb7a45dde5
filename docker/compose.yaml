# deltanav services (docker compose v2). From the repository root:
#   docker compose -f docker/compose.yaml --profile fly up              # one vehicle flies the shipped policy
#   docker compose -f docker/compose.yaml --profile train up            # trainer + 2 x 2 sims, one ROS domain
#   ROS_DOMAIN_ID=7 docker compose -f docker/compose.yaml --profile train up
# Every container uses the host's network (DDS discovery + the sims' MAVLink UDP ports on loopback), IPC
# namespace (Fast DDS shared-memory transport between containers) and PID namespace (Fast DDS derives
# participant GUIDs from host and PID: separate PID namespaces can collide), all in one ROS_DOMAIN_ID.
# The train setup is the same as on several machines: each "sims-*" service could run on another host
# with the same ROS_DOMAIN_ID (see README: spreading simulators over several machines).
name: deltanav

x-ros: &ros
  image: deltanav:jazzy
  build:
    context: ..
    dockerfile: docker/Dockerfile
  network_mode: host
  ipc: host
  pid: host
  environment:
    ROS_DOMAIN_ID: ${ROS_DOMAIN_ID:-42}
    ROS_AUTOMATIC_DISCOVERY_RANGE: ${ROS_AUTOMATIC_DISCOVERY_RANGE:-SUBNET}
  volumes:
    - ../runs:/work/runs
  stop_signal: SIGINT
  stop_grace_period: 15s

services:
  fly:
    <<: *ros
    profiles: [fly]
    command: [ros2, launch, uav_bringup, fly.launch.py]

  trainer:
    <<: *ros
    profiles: [train]
    command: [ros2, launch, uav_bringup, train.launch.py, "sims:=0", "total_sims:=4"]

  sims-a:
    <<: *ros
    profiles: [train]
    command: [ros2, launch, uav_bringup, train.launch.py, "sims:=2", "sim_offset:=0", "trainer:=false"]

  sims-b:
    <<: *ros
    profiles: [train]
    command: [ros2, launch, uav_bringup, train.launch.py, "sims:=2", "sim_offset:=2", "trainer:=false"]
