"""Damage analysis (docs/domain.md §8): outcome classes and the figures behind them."""
