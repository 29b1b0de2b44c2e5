"""What tests import: helpers that are not fixtures (those live in tests/conftest.py)."""
