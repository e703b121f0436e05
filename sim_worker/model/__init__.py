"""Flight dynamics model: opening and initialising the JSBSim aircraft, and trimming it."""
