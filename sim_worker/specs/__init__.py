"""Data contracts (pydantic), defined once and shared by CLI, workers, backend and UI."""
