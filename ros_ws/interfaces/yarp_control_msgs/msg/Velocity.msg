# A velocity command for the named joints; ref_accelerations is empty or one per velocity.
string[] names
float64[] velocities
float64[] ref_accelerations
