# Rules CORHDA adds to keys ros/rosdistro defines, for platforms rosdistro leaves out. rosdep takes a
# key's rules for one OS from the first source that has that OS (later sources only add other OSes),
# so this file is listed before rosdistro's 20-default.list:
#   echo "yaml file://$PWD/rosdep/corhda-overrides.yaml" | sudo tee /etc/ros/rosdep/sources.list.d/10-corhda.list
# Each entry keeps rosdistro's rules for that OS (tests/data/rosdistro_rules.yaml, same commit as
# tests/data/rosdistro_keys.yaml) and adds the missing versions; test_package_deps.py checks both.

# ruamel.yaml (rosbags' YAML): rosdistro has Debian buster and stretch only; bookworm and trixie ship
# the same apt package
python3-ruamel.yaml:
  debian:
    bookworm: [python3-ruamel.yaml]
    buster: [python3-ruamel.yaml]
    stretch: [python3-ruamel.yaml]
    trixie: [python3-ruamel.yaml]
