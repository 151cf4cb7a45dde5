"""ppo_gru_agent: recurrent PPO (GRU / LSTM) for deltanav, plain PyTorch; ROS shells live in *_node.py."""

VARIANTS = {
    # variant name -> (rnn_type, env kwargs that define the observation)
    "gru_delta": ("gru", {"delta_lidar": True}),
    "gru": ("gru", {"delta_lidar": False}),
    "lstm": ("lstm", {"delta_lidar": False}),
}
"""The contract variant names of docs/design.md section 5."""
