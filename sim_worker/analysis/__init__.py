"""Damage analysis (SPEC §8): outcome classes and the figures behind them."""
