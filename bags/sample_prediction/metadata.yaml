rosbag2_bagfile_information:
  version: 9
  storage_identifier: mcap
  duration:
    nanoseconds: 1715621416
  starting_time:
    nanoseconds_since_epoch: 1797319060030220154
  message_count: 129
  topics_with_message_count:
  - topic_metadata:
      name: /diagnostics
      type: diagnostic_msgs/msg/DiagnosticArray
      serialization_format: cdr
      offered_qos_profiles:
      - history: unknown
        depth: 0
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
      type_description_hash: RIHS01_5a8a36efb05fb25070fa0fb3810290c0e6cd4862b54a8fb975a1ee8dc55a333e
    message_count: 30
  - topic_metadata:
      name: /track/quality
      type: track_twin_msgs/msg/TrackQuality
      serialization_format: cdr
      offered_qos_profiles:
      - history: unknown
        depth: 0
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
      type_description_hash: RIHS01_3ea088af877def8b246247944b6696f100c28efcd2a64f6ca6c499b74b0ca158
    message_count: 4
  - topic_metadata:
      name: /track/geometry
      type: track_twin_msgs/msg/TrackGeometry
      serialization_format: cdr
      offered_qos_profiles:
      - history: unknown
        depth: 0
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
      type_description_hash: RIHS01_691215f089e37ccb28255bb07964887926101db08734e61ecae7a3b42aada6d1
    message_count: 4
  - topic_metadata:
      name: /track/response
      type: track_twin_msgs/msg/TrackResponse
      serialization_format: cdr
      offered_qos_profiles:
      - history: unknown
        depth: 0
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
      type_description_hash: RIHS01_dbfae06bb843b48ce44870909830a92eab7c8a59a7b7cd73187873961f7b7d32
    message_count: 4
  - topic_metadata:
      name: /track/settlement
      type: track_twin_msgs/msg/SettlementState
      serialization_format: cdr
      offered_qos_profiles:
      - history: unknown
        depth: 0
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
      type_description_hash: RIHS01_99c8baf506249c72d7e1fe69d33737f43df01c367cd570f2b548f7069ba345c3
    message_count: 3
  - topic_metadata:
      name: /train/passage
      type: track_twin_msgs/msg/TrainPassage
      serialization_format: cdr
      offered_qos_profiles:
      - history: unknown
        depth: 0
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
      type_description_hash: RIHS01_64d36b123e1000eae4fb9cca717a0738c847d163d8f03b7f2dc066ea6bc1120b
    message_count: 4
  - topic_metadata:
      name: /vehicle/state
      type: track_twin_msgs/msg/VehicleState
      serialization_format: cdr
      offered_qos_profiles:
      - history: unknown
        depth: 0
        reliability: best_effort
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
      type_description_hash: RIHS01_051556967c2e6539a89f8c2bf3a8c9dc7c420390786e076f31d48e33e35632ff
    message_count: 80
  compression_format: ''
  compression_mode: ''
  relative_file_paths:
  - sample_prediction_0.mcap
  files:
  - path: sample_prediction_0.mcap
    starting_time:
      nanoseconds_since_epoch: 1797319060030220154
    duration:
      nanoseconds: 1715621416
    message_count: 129
  custom_data: ~
  ros_distro: jazzy
