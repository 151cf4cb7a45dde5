"""uav_common: the parameter declarations and the main() that every deltanav node shares."""
