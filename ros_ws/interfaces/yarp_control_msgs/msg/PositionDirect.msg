# A set-point for the named joints, applied at once (no trajectory): only after set_modes put
# them in POSITION_DIRECT.
string[] names
float64[] positions
