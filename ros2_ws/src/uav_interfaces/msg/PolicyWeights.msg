# A versioned set of policy weights. data holds a safe tensor format (e.g. safetensors),
# never a pickle.
uint32 version
string variant            # gru_delta, gru or lstm
string format             # how data is encoded, e.g. "safetensors"
string metadata_json      # observation / action layout and other checkpoint metadata
uint8[] data
