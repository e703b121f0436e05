"""The run engine: one run = aircraft + mission + fault schedule + seed -> time series and events."""
