# FOSTFPID three-link arm graph on a full ROS 2 Jazzy install.
#
#   docker build -f docker/Dockerfile -t fost:jazzy .
#   docker run --rm -it fost:jazzy ros2 run fost_controller controller_node
#   docker run --rm -it fost:jazzy ros2 launch fost_study study.launch.py study:=tracking
#
# The package manifests are the same ones the wheel build uses: rosdep installs what
# package.xml declares; the few pip-only packages (numba, rosbags, mcap) come from the same pinned
# requirements file, constrained to the image's apt numpy so that the ROS Python extensions
# built against it keep working.
FROM ros:jazzy-ros-base

SHELL ["/bin/bash", "-o", "pipefail", "-c"]
ENV DEBIAN_FRONTEND=noninteractive
WORKDIR /ws

COPY ros2_ws/src /ws/src
COPY requirements/python.txt /tmp/requirements-python.txt

RUN apt-get update \
 && rosdep update --rosdistro jazzy \
 && rosdep install --from-paths src --ignore-src --rosdistro jazzy -y \
 && apt-get install -y --no-install-recommends python3-pip \
 && rm -rf /var/lib/apt/lists/*

# pip-only packages, keeping apt's numpy/scipy/matplotlib/yaml/pytest (the pins in
# python.txt for those are for the wheel venv only).
RUN python3 -c 'import numpy; print(f"numpy=={numpy.__version__}")' > /tmp/constraints.txt \
 && grep -E '^(numba|llvmlite|rosbags|mcap|mcap-ros2-support|scikit-fuzzy|psutil)==' \
      /tmp/requirements-python.txt > /tmp/requirements-pip-only.txt \
 && pip3 install --break-system-packages --no-cache-dir -c /tmp/constraints.txt \
      -r /tmp/requirements-pip-only.txt

RUN source /opt/ros/jazzy/setup.bash \
 && colcon build --event-handlers console_cohesion+ --cmake-args -DBUILD_TESTING=OFF

# /ros_entrypoint.sh sources /opt/ros/jazzy; add the workspace overlay.
RUN sed -i 's|^exec "\$@"|source /ws/install/setup.bash\nexec "$@"|' /ros_entrypoint.sh
ENTRYPOINT ["/ros_entrypoint.sh"]
CMD ["ros2", "launch", "fost_study", "study.launch.py"]
