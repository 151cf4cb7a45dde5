# A LiDAR scan together with its Delta-LiDAR: the current scan minus the previous scan
# registered into the current ego frame with the SE(2) odometry increment.
std_msgs/Header header

float32 angle_min         # [rad] angle of the first beam
float32 angle_increment   # [rad] between beams
float32 range_min         # [m]
float32 range_max         # [m]

float32[] ranges          # [m] current scan, clipped to [range_min, range_max]
float32[] delta           # [m] current minus registered previous, one per beam

geometry_msgs/Pose2D ego_motion  # SE(2) increment (x, y, theta) from the previous scan to this one
float32 dt                # [s] time between the two scans
