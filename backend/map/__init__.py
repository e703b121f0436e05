"""The run map's base layer: which offline tile source the UI may use."""
