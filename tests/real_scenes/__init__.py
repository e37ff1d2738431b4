"""Real scenes for tests/test_real_scenes.py: our scenes, their assets (assets.py) and the harness (harness.py)."""
