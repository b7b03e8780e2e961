rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data: null
  duration:
    nanoseconds: 4102776501
  files:
  - duration:
      nanoseconds: 4102776501
    message_count: 6136
    path: sample_cycle.mcap
    starting_time:
      nanoseconds_since_epoch: 1797466784348213926
  message_count: 6136
  relative_file_paths:
  - sample_cycle.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1797466784348213926
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 1
    topic_metadata:
      name: /corhda/pick_poses
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 2000
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: reliable
      serialization_format: cdr
      type: geometry_msgs/msg/PoseStamped
      type_description_hash: 
        RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8
  - message_count: 1
    topic_metadata:
      name: /corhda/plan
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 2000
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: reliable
      serialization_format: cdr
      type: corhda_msgs/msg/TrajectoryChunk
      type_description_hash: 
        RIHS01_5bbc43a8285f8e0948a33aabdfa449386397b929789ea6eec0c5b6bf94d3dd59
  - message_count: 1
    topic_metadata:
      name: /corhda/force_plan
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 2000
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: reliable
      serialization_format: cdr
      type: corhda_msgs/msg/ForcePlanChunk
      type_description_hash: 
        RIHS01_50330a57bda81dba77987bd759f3552494ffe0696ba5b61b670af4f65d2d55f8
  - message_count: 3
    topic_metadata:
      name: /corhda/plan_status
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 2000
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: reliable
      serialization_format: cdr
      type: corhda_msgs/msg/PlanStatus
      type_description_hash: 
        RIHS01_f72546f97066f49f36c9dde0c6603503b071d270a7c9efe5b6597d0fbda20bf5
  - message_count: 2661
    topic_metadata:
      name: /corhda/drive/command
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 2000
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: reliable
      serialization_format: cdr
      type: corhda_msgs/msg/DriveCommand
      type_description_hash: 
        RIHS01_560bae3cd41d7654946f24675da6797cf17f17fcca9a9f19b9275b5a7d4a1868
  - message_count: 2661
    topic_metadata:
      name: /corhda/drive/state
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 2000
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: reliable
      serialization_format: cdr
      type: corhda_msgs/msg/DriveState
      type_description_hash: 
        RIHS01_8422341ee4c891e12c4629547b694e8cfc0b2d8a15e33554f94bcd40b29f443b
  - message_count: 268
    topic_metadata:
      name: /corhda/controller/status
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 2000
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: reliable
      serialization_format: cdr
      type: corhda_msgs/msg/ControllerStatus
      type_description_hash: 
        RIHS01_ced8ffe3e25119c94a5fce524eda28765079e32a00b378625152b6bad0a8ca08
  - message_count: 267
    topic_metadata:
      name: /corhda/sim/load_cells
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 2000
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: reliable
      serialization_format: cdr
      type: corhda_msgs/msg/LoadCells
      type_description_hash: 
        RIHS01_5b28c9ebe1d372b9af0709920154c733e8d12635717ba11b2c31afa0f26156f8
  - message_count: 267
    topic_metadata:
      name: /corhda/sim/ground_truth
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 2000
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: reliable
      serialization_format: cdr
      type: corhda_msgs/msg/GroundTruth
      type_description_hash: 
        RIHS01_41857332493c4b4a0712b09225c7fed8f5ea5c002cd809d1e74a2605ff93657d
  - message_count: 6
    topic_metadata:
      name: /diagnostics
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 2000
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: reliable
      serialization_format: cdr
      type: diagnostic_msgs/msg/DiagnosticArray
      type_description_hash: 
        RIHS01_5a8a36efb05fb25070fa0fb3810290c0e6cd4862b54a8fb975a1ee8dc55a333e
  version: 9
