rosbag2_bagfile_information:
  compression_format: zstd
  compression_mode: file
  custom_data: null
  duration:
    nanoseconds: 3196468056
  files:
  - duration:
      nanoseconds: 3196468056
    message_count: 2240
    path: short_gait_ros2_mcap.mcap.zstd
    starting_time:
      nanoseconds_since_epoch: 1765000000001554103
  message_count: 2240
  relative_file_paths:
  - short_gait_ros2_mcap.mcap.zstd
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1765000000001554103
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 640
    topic_metadata:
      name: /imu/data
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/Imu
      type_description_hash: 
        RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b
  - message_count: 640
    topic_metadata:
      name: /left_foot/wrench
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/WrenchStamped
      type_description_hash: 
        RIHS01_8dc3deaf06b2ab281f9f9a742a8961c328ca7cec16e3fd6586d3a5c83fa78f77
  - message_count: 640
    topic_metadata:
      name: /right_foot/wrench
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/WrenchStamped
      type_description_hash: 
        RIHS01_8dc3deaf06b2ab281f9f9a742a8961c328ca7cec16e3fd6586d3a5c83fa78f77
  - message_count: 320
    topic_metadata:
      name: /zmp
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/PointStamped
      type_description_hash: 
        RIHS01_4c0296af86e01e562e9e0405d138a01537247580076c58ea38d7923ac1045897
  version: 9
