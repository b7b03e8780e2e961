# rosdep keys of CORHDA that ros/rosdistro does not define (checked: rosdep/python.yaml, see
# tests/data/rosdistro_keys.yaml for the commit). Add them to rosdep with
#   echo "yaml file://$PWD/rosdep/corhda.yaml" | sudo tee /etc/ros/rosdep/sources.list.d/50-corhda.list
#   rosdep update
# (from the workspace root), then `rosdep install --from-paths src --ignore-src -y` installs them with pip.

# DAQP, the default QP solver of qpsolvers in corhda_fd (qp.py)
python3-daqp-pip:
  debian:
    pip:
      packages: [daqp]
  osx:
    pip:
      packages: [daqp]
  ubuntu:
    pip:
      packages: [daqp]
# quadprog, corhda_fd's second-opinion QP solver
python3-quadprog-pip:
  debian:
    pip:
      packages: [quadprog]
  osx:
    pip:
      packages: [quadprog]
  ubuntu:
    pip:
      packages: [quadprog]
# dask.distributed (pulls dask): the LocalCluster of `corhda robustness` sweeps (corhda_eval)
python3-distributed-pip:
  debian:
    pip:
      packages: [distributed]
  osx:
    pip:
      packages: [distributed]
  ubuntu:
    pip:
      packages: [distributed]
# zstd bag compression before Python 3.14 (compression.zstd)
python3-backports-zstd-pip:
  debian:
    pip:
      packages: [backports.zstd]
  osx:
    pip:
      packages: [backports.zstd]
  ubuntu:
    pip:
      packages: [backports.zstd]
# foxglove-sdk (Python): the Foxglove WebSocket server of corhda_viz' live view (foxglove_live);
# ros/rosdistro has none (it releases the C++ foxglove_bridge and foxglove_msgs only)
python3-foxglove-sdk-pip:
  debian:
    pip:
      packages: [foxglove-sdk]
  osx:
    pip:
      packages: [foxglove-sdk]
  ubuntu:
    pip:
      packages: [foxglove-sdk]
