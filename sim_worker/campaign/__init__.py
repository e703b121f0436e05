"""Campaigns: load and validate specs, expand them into runs, run them locally on all cores."""
