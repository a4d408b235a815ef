rosbag2_bagfile_information:
  version: 9
  storage_identifier: mcap
  duration:
    nanoseconds: 31536000000000000
  starting_time:
    nanoseconds_since_epoch: 1767571200000000000
  message_count: 36508
  topics_with_message_count:
  - topic_metadata:
      name: /field/survey
      type: track_twin_msgs/msg/TrackSurvey
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 16
        reliability: reliable
        durability: transient_local
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_36d83f63b630681ec74dc65806d7fd69983795290356fb1b5032988dabf4d51f
    message_count: 4
  - topic_metadata:
      name: /field/sensors
      type: track_twin_msgs/msg/WaysideSensors
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_01aa7e374a0a24b3f8c6417d66f226b03aee8851d427aebe79f7ff03cba47f10
    message_count: 4
  - topic_metadata:
      name: /field/train_events
      type: track_twin_msgs/msg/TrainEvent
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 1000
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_367e9df86061191faed303773a5d7574035843dd8bcda75d2c85fef5094ed948
    message_count: 36500
  compression_format: ''
  compression_mode: ''
  relative_file_paths:
  - field_synthetic_0.mcap
  files:
  - path: field_synthetic_0.mcap
    starting_time:
      nanoseconds_since_epoch: 1767571200000000000
    duration:
      nanoseconds: 31536000000000000
    message_count: 36508
  custom_data: ~
  ros_distro: jazzy
