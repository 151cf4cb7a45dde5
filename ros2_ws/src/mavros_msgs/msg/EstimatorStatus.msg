# EstimatorStatus: the estimator's health flags (ESTIMATOR_STATUS).
# Wire-compatible with MAVROS's mavros_msgs/msg/EstimatorStatus (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

std_msgs/Header header
bool attitude_status_flag

bool velocity_horiz_status_flag
bool velocity_vert_status_flag

bool pos_horiz_rel_status_flag
bool pos_horiz_abs_status_flag

bool pos_vert_abs_status_flag
bool pos_vert_agl_status_flag

bool const_pos_mode_status_flag

bool pred_pos_horiz_rel_status_flag
bool pred_pos_horiz_abs_status_flag

bool gps_glitch_status_flag
bool accel_error_status_flag
