# One step of an episode as seen by the simulator: the reward, its terms and the episode's state.
std_msgs/Header header

uint32 episode
uint64 step

float32 reward
float32 reward_goal
float32 reward_collision
float32 reward_stability
float32 reward_smoothness
float32 reward_progress

bool collision            # a collision started at this step
bool goal_reached
bool terminated
bool truncated

float32 distance_to_goal  # [m]
uint32 collisions         # collision onsets so far in this episode
