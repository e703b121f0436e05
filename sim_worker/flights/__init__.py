"""Real flight logs: import (ULog, DataFlash, tlog, CSV/Parquet), validation against runs, replay (docs/flights.md)."""
