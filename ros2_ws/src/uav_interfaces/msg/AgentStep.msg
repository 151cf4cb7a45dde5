# What the policy saw and did for one simulator step (the trainer's rollout record).
std_msgs/Header header

uint64 step               # the sim step this answers
uint32 episode
uint32 policy_version     # PolicyWeights.version that produced the action

float32[] observation
float32[] action
float32 log_prob
float32 value
bool active               # the action was flown: vehicle in OFFBOARD and armed (only these are training data)
