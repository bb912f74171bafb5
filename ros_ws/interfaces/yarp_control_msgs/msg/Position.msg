# A position move of the named joints (radians for revolute joints). An empty names list means
# every joint of the board, in its order; ref_velocities is empty or one speed per position.
string[] names
float64[] positions
float64[] ref_velocities
