"""The 3D view of a run (viser): the aircraft's pose and path, live or from the stored time series."""
