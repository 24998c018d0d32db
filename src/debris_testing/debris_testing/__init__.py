"""Test support: the stand-in flight computer, process helpers, polling and shared test worlds."""
