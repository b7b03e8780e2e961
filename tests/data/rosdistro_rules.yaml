# The debian and ubuntu rules of the system keys in rosdistro_keys.yaml, copied from ros/rosdistro's
# rosdep/python.yaml at the commit named there (8468e88ccd523427f9131e39d2af0938f1c298b2): the
# input of test_package_deps.py's rosdep resolution for ubuntu:noble and debian:bookworm.
python3-matplotlib:
  debian: [python3-matplotlib]
  ubuntu: [python3-matplotlib]
python3-numba:
  debian: [python3-numba]
  ubuntu: [python3-numba]
python3-numpy:
  debian: [python3-numpy]
  ubuntu: [python3-numpy]
python3-psutil:
  debian: [python3-psutil]
  ubuntu: [python3-psutil]
python3-pyads-pip:
  debian:
    pip:
      packages: [pyads]
  ubuntu:
    pip:
      packages: [pyads]
python3-pytest:
  debian: [python3-pytest]
  ubuntu: [python3-pytest]
python3-qpsolvers-pip:
  debian:
    pip:
      packages: [qpsolvers]
  ubuntu:
    pip:
      packages: [qpsolvers]
python3-rosbags-pip:
  debian:
    pip:
      packages: [rosbags]
  ubuntu:
    pip:
      packages: [rosbags]
python3-ruamel.yaml:
  debian:
    buster: [python3-ruamel.yaml]
    stretch: [python3-ruamel.yaml]
  ubuntu: [python3-ruamel.yaml]
python3-scipy:
  debian: [python3-scipy]
  ubuntu: [python3-scipy]
python3-websockets:
  debian: [python3-websockets]
  ubuntu: [python3-websockets]
python3-yaml:
  debian: [python3-yaml]
  ubuntu: [python3-yaml]
