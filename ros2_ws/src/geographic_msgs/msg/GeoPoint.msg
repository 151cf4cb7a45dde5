# A point on the WGS 84 ellipsoid.
# Wire-compatible with geographic_msgs/msg/GeoPoint (ros-geographic-info): the same fields and types.

# degrees, north positive
float64 latitude

# degrees, east positive
float64 longitude

# metres above the WGS 84 ellipsoid (NaN when not known)
float64 altitude
