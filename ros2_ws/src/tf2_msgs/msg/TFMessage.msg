# A set of transforms, as /tf and /tf_static carry them.
# Wire-compatible with tf2_msgs/msg/TFMessage (ros2/geometry2): the same field and type.

geometry_msgs/TransformStamped[] transforms
