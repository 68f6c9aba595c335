"""A plugin module that ends the process when imported (tests/test_hostile_plugins.py)."""

raise SystemExit(3)
