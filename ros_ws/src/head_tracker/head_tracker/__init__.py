"""Head tracker: turns the neck to centre the detected tool (the paper's Head Tracker)."""
