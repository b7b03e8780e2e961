"""CORHDA bags: rosbag2 v9 record / play / info / reindex on rclpy + rosbags (rosbag2 is not on PyPI).

msg_types: BagError and the rosbags typestore; bag: reader, writer, recorder, player and the CLI
verbs; bag_reindex: metadata.yaml from the storage, salvage of a killed MCAP; recorder_main: the
demo's recorder process; cli: the `corhda bag` sub-command.
"""
