"""Faults as data (docs/domain.md §4-§6): the catalog, each mode's effects, and the injector that applies
y_s = k y + d (sensors) and u_m = k u_c + d (servos)."""
