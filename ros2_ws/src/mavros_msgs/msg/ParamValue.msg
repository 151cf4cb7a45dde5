# A parameter value as in MAVROS: integer when integer != 0, else float when real != 0.0, else zero.

int64 integer
float64 real
