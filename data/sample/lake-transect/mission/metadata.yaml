rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data: null
  duration:
    nanoseconds: 220039318933
  files:
  - duration:
      nanoseconds: 220039318933
    message_count: 52315
    path: mission.mcap
    starting_time:
      nanoseconds_since_epoch: 1700000000007019296
  message_count: 52315
  relative_file_paths:
  - mission.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1700000000007019296
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 22000
    topic_metadata:
      name: /imu/data
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/Imu
      type_description_hash: 
        RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b
  - message_count: 22000
    topic_metadata:
      name: /imu/mag
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/MagneticField
      type_description_hash: 
        RIHS01_e80f32f56a20486c9923008fc1a1db07bbb273cbbf6a5b3bfa00835ee00e4dff
  - message_count: 1714
    topic_metadata:
      name: /dvl/data
      offered_qos_profiles: []
      serialization_format: cdr
      type: waterlinked_a50_ros_driver/msg/DVL
      type_description_hash: 
        RIHS01_0bd8cfdb32cf99f3f446bfb15e406b7ec48fc417441e7774bad4a4405edb9306
  - message_count: 2200
    topic_metadata:
      name: /pressure
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/FluidPressure
      type_description_hash: 
        RIHS01_22dfb2b145a0bd5a31a1ac3882a1b32148b51d9b2f3bab250290d66f3595bc32
  - message_count: 4401
    topic_metadata:
      name: /thrusters/input
      offered_qos_profiles: []
      serialization_format: cdr
      type: std_msgs/msg/Float64MultiArray
      type_description_hash: 
        RIHS01_1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f
  version: 9
