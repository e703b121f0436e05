"""The `uavsim` command line."""
